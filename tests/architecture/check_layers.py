#!/usr/bin/env python3
"""Checks the layer rule of docs/architecture.md on include/otdf:

  * a header includes headers of its own folder and of LOWER layers only;
  * xtensor is reached (directly or through other otdf headers) only from data/ and from the
    layers that read or write dataset files (algo/checked_scores.hpp, collect/).

Usage: check_layers.py INCLUDE_DIR        exit 1 and one line per violation
       check_layers.py --selftest         the checker itself catches planted violations
"""
import os
import re

import planted

# Lower number = lower layer. Same number, different folder: independent, may not include
# each other.
RANK = {"core": 0, "nn": 1, "ot": 1, "data": 2, "mpi": 2, "behavior": 3, "env": 3, "rl": 4, "algo": 5, "io": 6, "collect": 7}
NO_XTENSOR = ("core", "nn", "ot", "mpi", "io", "behavior", "env", "rl")
TOP_LEVEL = ("otdf.hpp", "version.hpp")  # umbrella and version: outside the layers
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', re.M)


def headers(root):
    base = os.path.join(root, "otdf")
    for d, _, files in os.walk(base):
        for f in files:
            if f.endswith(".hpp"):
                path = os.path.join(d, f)
                yield os.path.relpath(path, root).replace(os.sep, "/"), path


def layer_of(rel):  # "otdf/ot/detail/blocks.hpp" -> "ot"
    parts = rel.split("/")
    return parts[1] if len(parts) > 2 else None


def check(root):
    graph, direct_xt, errors = {}, set(), []
    for rel, path in headers(root):
        text = open(path, encoding="utf-8").read()
        incs = INCLUDE.findall(text)
        graph[rel] = [name for kind, name in incs if kind == '"' and name.startswith("otdf/")]
        if any(name.startswith("xtensor/") for _, name in incs):
            direct_xt.add(rel)
    for rel, deps in sorted(graph.items()):
        src = layer_of(rel)
        if src is None:
            continue
        if src not in RANK:
            errors.append(f"{rel}: folder '{src}' has no layer in check_layers.py (add it and to docs/architecture.md)")
            continue
        for dep in deps:
            dst = layer_of(dep)
            if dep not in graph:
                errors.append(f"{rel}: includes '{dep}', which does not exist")
            elif dst is not None and dst != src and dst in RANK and RANK[dst] >= RANK[src]:
                errors.append(f"{rel}: layer '{src}' (rank {RANK[src]}) includes '{dep}' of layer '{dst}' (rank {RANK[dst]})")
    # transitive xtensor reach
    memo = {}

    def reaches(rel, stack=()):
        if rel in memo:
            return memo[rel]
        if rel in stack:
            return None
        chain = [rel] if rel in direct_xt else None
        for dep in graph.get(rel, []):
            if chain:
                break
            sub = reaches(dep, stack + (rel,))
            if sub:
                chain = [rel] + sub
        memo[rel] = chain
        return chain

    for rel in sorted(graph):
        if layer_of(rel) in NO_XTENSOR:
            chain = reaches(rel)
            if chain:
                errors.append(f"{rel}: reaches xtensor through {' -> '.join(chain)} (only data/ may use xtensor)")
    return errors


def selftest():
    cases = {
        "clean": ({"otdf/core/a.hpp": "", "otdf/ot/b.hpp": '#include "otdf/core/a.hpp"'}, 0),
        "upward include": ({"otdf/core/a.hpp": "", "otdf/ot/b.hpp": '#include "otdf/rl/c.hpp"', "otdf/rl/c.hpp": ""}, 1),
        "sideways include": ({"otdf/nn/a.hpp": '#include "otdf/ot/b.hpp"', "otdf/ot/b.hpp": ""}, 1),
        "xtensor through data": ({"otdf/data/d.hpp": "#include <xtensor/xtensor.hpp>",
                                  "otdf/rl/r.hpp": '#include "otdf/data/d.hpp"'}, 1),
        "xtensor in data": ({"otdf/data/d.hpp": "#include <xtensor/xtensor.hpp>"}, 0),
        "unknown folder": ({"otdf/gui/w.hpp": ""}, 1),
    }
    return planted.run_cases(cases, check)


if __name__ == "__main__":
    planted.main(check, selftest, "layer violation", "layers ok: every include points to its own folder or a lower layer")
