#!/usr/bin/env python3
"""The solver's readability rules (issue #22, item 5), checked on its sources.

Every function body in the given C++ files is at most MAX_LINES lines long,
and blocks nest at most MAX_NESTING deep inside it (the body itself is depth
0; a loop in a loop in an if is 3). Member functions of structs count as
functions; lambdas and braced initialisers count as blocks.

Usage: check_solver_structure.py FILE...   (exit 1 with one line per breach)
       check_solver_structure.py --self-test
"""
import re
import sys

MAX_LINES = 60
MAX_NESTING = 3


def strip(src):
    """The source without comments, string and character literals (lines kept)."""
    out, i, n = [], 0, len(src)
    while i < n:
        c = src[i]
        if src.startswith("//", i):
            j = src.find("\n", i)
            i = n if j < 0 else j
        elif src.startswith("/*", i):
            j = src.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * src.count("\n", i, j))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and src[j] != c:
                j += 2 if src[j] == "\\" else 1
            out.append(c + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def scope_kind(head):
    """'scope' for a namespace, struct, class, union, enum or extern block
    (whose braces hold functions), else 'block'."""
    head = head.strip()
    if re.search(r"\bnamespace\b[\w:\s]*$", head) or re.search(r'\bextern\s*""$', head):
        return "scope"
    if re.search(r"\b(struct|class|union|enum)\b", head) and "(" not in head and "=" not in head:
        return "scope"
    return "block"


def breaches(path, src):
    text = strip(src)
    found = []
    stack = []  # (kind, line of its '{')
    depth_max = 0
    line = 1
    last = 0  # where the current statement's head starts
    for i, c in enumerate(text):
        if c == "\n":
            line += 1
        elif c in ";}":
            pass
        if c == "{":
            kind = scope_kind(text[last:i])
            in_function = any(k == "block" for k, _ in stack)
            if kind == "scope" and in_function:
                kind = "block"  # a local struct is nesting too
            stack.append((kind, line))
            if kind == "block":
                depth = sum(1 for k, _ in stack if k == "block") - 1
                if not in_function:
                    depth_max = 0
                depth_max = max(depth_max, depth)
            last = i + 1
        elif c == "}":
            kind, start = stack.pop() if stack else ("scope", line)
            if kind == "block" and not any(k == "block" for k, _ in stack):
                lines = line - start + 1
                head = src.split("\n")[start - 1].strip()[:60]
                if lines > MAX_LINES:
                    found.append(f"{path}:{start}: function of {lines} lines (at most {MAX_LINES}): {head}")
                if depth_max > MAX_NESTING:
                    found.append(f"{path}:{start}: blocks nested {depth_max} deep (at most {MAX_NESTING}): {head}")
            last = i + 1
        elif c == ";":
            last = i + 1
    return found


SELF_TEST_OK = """
namespace a {
struct S {
  int f(int x) { if (x) { for (;;) { while (x) { --x; } } } return x; }
};
void g() { const char* s = "{{{{"; (void)s; }
}
"""
SELF_TEST_DEEP = "void f() { if (1) { if (1) { if (1) { if (1) { } } } } }\n"
SELF_TEST_LONG = "void f() {\n" + "  ;\n" * MAX_LINES + "}\n"


def self_test():
    ok = not breaches("ok", SELF_TEST_OK)
    deep = any("nested 4 deep" in b for b in breaches("deep", SELF_TEST_DEEP))
    long_ = any(f"function of {MAX_LINES + 2} lines" in b for b in breaches("long", SELF_TEST_LONG))
    for name, passed in (("a compliant file passes", ok), ("nesting 4 fails", deep), ("a long function fails", long_)):
        print(("ok   " if passed else "FAIL ") + name)
    return 0 if ok and deep and long_ else 1


def main(argv):
    if argv[1:] == ["--self-test"]:
        return self_test()
    if len(argv) < 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    found = []
    for path in argv[1:]:
        with open(path, encoding="utf-8") as f:
            found += breaches(path, f.read())
    for b in found:
        print(b)
    print(f"{len(argv) - 1} files, {len(found)} breaches (functions <= {MAX_LINES} lines, nesting <= {MAX_NESTING})")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
