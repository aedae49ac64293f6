// Counts every heap allocation in the process (global operator new replaced),
// so that tests can prove the real-time paths allocate nothing. Include in
// exactly one translation unit of a test binary.
#pragma once

#include <cstdlib>
#include <new>

namespace pcc::test {
// Per thread: the real-time path runs on one thread, while libraries (LCM's
// receive thread, for one) may allocate on others.
inline thread_local long t_allocations = 0;
/// Allocations made so far by the calling thread.
inline long allocations() { return t_allocations; }
}  // namespace pcc::test

// GCC cannot see that the replaced new and delete below pair malloc with free.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t n) {
  ++pcc::test::t_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  ++pcc::test::t_allocations;
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

#pragma GCC diagnostic pop
