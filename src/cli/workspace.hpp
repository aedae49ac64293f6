// `pcc-ik workspace`: a workspace map over a box grid, written as a Zarr store.
#pragma once

#include <string>
#include <vector>

namespace pcc::cli {

// args[0] is "workspace". Returns the exit code (0, 1: a file or the
// configuration, 2: the command line).
int run_workspace(const std::vector<std::string>& args);

}  // namespace pcc::cli
