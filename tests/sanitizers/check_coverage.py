#!/usr/bin/env python3
"""Checks that the sanitizer suite compiles every library header.

The sanitizer build (scripts/sanitize.sh) builds a subset of the test executables to stay
within CI's time. This script reads the compiler's dependency files (*.o.d, written by -MD)
of the targets that were built and fails, listing them, if any header under include/otdf/ is
included by none of them.

    check_coverage.py SOURCE_DIR BUILD_DIR TARGET...
"""
import pathlib
import sys


def headers_of(dep_file: pathlib.Path, include_dir: pathlib.Path) -> set:
    text = dep_file.read_text(errors="replace").replace("\\\n", " ")
    # Relative paths (ccache with base_dir writes them) are relative to the directory the
    # compiler ran in: the one holding the target's CMakeFiles/.
    compile_dir = next(d.parent for d in dep_file.parents if d.name == "CMakeFiles")
    found = set()
    for token in text.split():
        if token.endswith(":"):
            continue
        p = pathlib.Path(token)
        if not p.is_absolute():
            p = compile_dir / p
        try:
            found.add(p.resolve().relative_to(include_dir))
        except ValueError:
            pass
    return found


def main() -> int:
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    source, build = pathlib.Path(sys.argv[1]).resolve(), pathlib.Path(sys.argv[2]).resolve()
    targets = sys.argv[3:]
    include_dir = source / "include"
    every = {p.relative_to(include_dir) for p in (include_dir / "otdf").rglob("*.hpp")}
    covered = set()
    missing_targets = []
    for t in targets:
        deps = list(build.glob(f"**/CMakeFiles/{t}.dir/**/*.o.d"))
        if not deps:
            missing_targets.append(t)
        for d in deps:
            covered |= headers_of(d, include_dir)
    if missing_targets:
        print("check_coverage: no dependency files for targets: " + ", ".join(missing_targets))
        return 1
    uncovered = sorted(str(h) for h in every - covered)
    print(f"check_coverage: {len(every) - len(uncovered)} of {len(every)} headers under include/otdf "
          f"compiled by {len(targets)} sanitizer targets")
    if uncovered:
        print("check_coverage: headers no sanitizer target compiles:\n  " + "\n  ".join(uncovered))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
