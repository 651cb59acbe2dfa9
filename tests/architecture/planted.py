"""The shared harness of the architecture checkers: the self-test (each case is a planted file
tree and whether the checker must report a violation in it) and the command line."""
import inspect
import os
import sys
import tempfile


def run_cases(cases, check):
    """cases: {name: ({relative path: text}, expected violations)}; check(tree_root) -> errors.
    Prints one line per case that went wrong and a summary; returns the exit status."""
    failed = 0
    for name, (tree, expected) in cases.items():
        with tempfile.TemporaryDirectory() as tmp:
            for rel, text in tree.items():
                os.makedirs(os.path.dirname(os.path.join(tmp, rel)), exist_ok=True)
                with open(os.path.join(tmp, rel), "w") as f:
                    f.write(text + "\n")
            got = len(check(tmp))
            if (got > 0) != (expected > 0):
                print(f"selftest '{name}': expected {'a violation' if expected else 'none'}, got {got}")
                failed += 1
    print("selftest:", "FAILED" if failed else f"{len(cases)} cases ok")
    return 1 if failed else 0


def main(check, selftest, what, ok):
    """`checker ARGS...` prints one line per violation of check(*ARGS) and exits 1 if there is
    any, else prints `ok`; `checker --selftest` runs selftest()."""
    if sys.argv[1:] == ["--selftest"]:
        sys.exit(selftest())
    if len(sys.argv) - 1 != len(inspect.signature(check).parameters):
        print(sys.modules["__main__"].__doc__)
        sys.exit(2)
    errs = check(*sys.argv[1:])
    for e in errs:
        print(e)
    print(f"{len(errs)} {what}(s)" if errs else ok)
    sys.exit(1 if errs else 0)
