#!/usr/bin/env python3
"""Keeps the unit-test files of one layer compilable as one translation unit (unity build).

tests/CMakeLists.txt compiles the test files of a layer together (OTDF_UNITY_TESTS). That
works only if no file leaves names or using-directives at global scope, where the files after
it would see them: helpers of the same name collide, and `using namespace otdf;` changes what
a later file's unqualified names mean. The rule (docs/guide.md, section 1):
  * tests/<layer>/test_<name>.cpp keeps all its code in `namespace <layer>_test_<name> { }`;
    only explicit specializations (`template <> struct otdf::...`) stand outside it;
  * a header under tests/ has no using-directive at global scope.

Usage: check_test_namespaces.py TESTS_DIR    exit 1 and one line per violation
       check_test_namespaces.py --selftest   the checker catches planted cases
"""
import os
import re

import planted

LAYERS = ("core", "ot", "nn", "behavior", "rl", "data", "algo", "env")
# Comments, string / character literals and preprocessor lines carry no declarations.
NOISE = re.compile(r'//[^\n]*|/\*.*?\*/|R"([^(]*)\(.*?\)\1"|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'|^\s*#[^\n]*',
                   re.S | re.M)


def top_level(text):
    """The global-scope declarations of a C++ file: (head, has_body) pairs, where head is the
    text before a top-level `{` (has_body) or `;`."""
    code = NOISE.sub(" ", text)
    out, depth, head = [], 0, []
    for ch in code:
        if depth == 0 and ch in "{;":
            h = " ".join("".join(head).split())
            if h or ch == "{":
                out.append((h, ch == "{"))
            head = []
        elif depth == 0:
            head.append(ch)
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
    return out


def check_test_file(path, expected):
    errors = []
    for head, has_body in top_level(open(path, encoding="utf-8").read()):
        if has_body and head == f"namespace {expected}":
            continue
        if head.startswith("template <>") and "otdf::" in head:
            continue  # a specialization of a library template must stand in otdf's namespace
        if not has_body and head == "":
            continue
        errors.append(f"{path}: `{head[:70]}` at global scope (keep the file's code in namespace {expected})")
    return errors


def check_header(path):
    return [f"{path}: `{head[:70]}` at global scope (a using-directive in a test header reaches every later test file)"
            for head, has_body in top_level(open(path, encoding="utf-8").read())
            if not has_body and head.startswith("using namespace")]


def check(tests_dir):
    errors = []
    for root, _, files in os.walk(tests_dir):
        rel = os.path.relpath(root, tests_dir)
        for f in sorted(files):
            path = os.path.join(root, f)
            if rel in LAYERS and f.startswith("test_") and f.endswith(".cpp"):
                errors += check_test_file(path, f"{rel}_{f[:-4]}")
            elif f.endswith(".hpp") and (rel == "." or rel in LAYERS):
                errors += check_header(path)
    return errors


def selftest():
    good = ('#include <doctest/doctest.h>\n// a comment with { and ; inside\n'
            'namespace ot_test_x {\nusing namespace otdf;\nnamespace {\nint f() { return 1; }\n}  // namespace\n'
            'TEST_CASE("a { brace in a string") { CHECK(f() == 1); }\n}  // namespace ot_test_x')
    cases = {
        "clean": ({"ot/test_x.cpp": good, "ot/util.hpp": "namespace u {\nusing namespace otdf;\n}"}, 0),
        "a using-directive at global scope": ({"ot/test_x.cpp": "using namespace otdf;\n" + good}, 1),
        "a test case at global scope": ({"ot/test_x.cpp": good + '\nTEST_CASE("y") { CHECK(true); }'}, 1),
        "a helper in the global anonymous namespace": ({"ot/test_x.cpp": "namespace {\nint g() { return 2; }\n}\n" + good}, 1),
        "a namespace of another name": ({"nn/test_y.cpp": good.replace("ot_test_x", "ot_test_y")}, 1),
        "a library specialization outside": ({"core/test_e.cpp": "template <>\nstruct otdf::EnumNames<E> {\n  int x;\n};\n"
                                              + good.replace("ot_test_x", "core_test_e")}, 0),
        "a global using-directive in a test header": ({"ot/util.hpp": "using namespace otdf::ot;"}, 1),
        "a file outside the layers": ({"cli/test_z.cpp": "using namespace otdf;"}, 0),
    }
    return planted.run_cases(cases, check)


if __name__ == "__main__":
    planted.main(check, selftest, "violation", "test namespaces ok: every test file keeps its code in its own namespace")
