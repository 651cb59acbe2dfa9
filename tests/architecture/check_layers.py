#!/usr/bin/env python3
"""Checks the layer rule of docs/architecture.md on include/otdf:

  * a header includes headers of its own folder and of LOWER layers only;
  * xtensor is reached (directly or through other otdf headers) only from data/ and from the
    layers that read or write dataset files (algo/checked_scores.hpp, collect/);
  * MuJoCo is reached only from env/ and collect/, and not from the MuJoCo-free env headers
    (the Environment concept, evaluation of any environment, robot names, normalized scores),
    so a custom environment and the io component need no MuJoCo.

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
MUJOCO_FREE_ENV = ("otdf/env/environment.hpp", "otdf/env/episodes.hpp", "otdf/env/mujoco_warnings.hpp",
                   "otdf/env/robot.hpp", "otdf/env/normalized_score.hpp")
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
    graph, direct_xt, direct_mj, errors = {}, set(), set(), []
    for rel, path in headers(root):
        text = open(path, encoding="utf-8").read()
        incs = INCLUDE.findall(text)
        graph[rel] = [name for kind, name in incs if kind == '"' and name.startswith("otdf/")]
        if any(name.startswith("xtensor/") for _, name in incs):
            direct_xt.add(rel)
        if any(name.startswith("mujoco/") for _, name in incs):
            direct_mj.add(rel)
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
    def reach(direct):  # rel -> the include chain to a header in `direct`, or None
        memo = {}

        def reaches(rel, stack=()):
            if rel in memo:
                return memo[rel]
            if rel in stack:
                return None
            chain = [rel] if rel in direct else None
            for dep in graph.get(rel, []):
                if chain:
                    break
                sub = reaches(dep, stack + (rel,))
                if sub:
                    chain = [rel] + sub
            memo[rel] = chain
            return chain
        return reaches

    reaches_xt, reaches_mj = reach(direct_xt), reach(direct_mj)
    for rel in sorted(graph):
        if layer_of(rel) in NO_XTENSOR:
            chain = reaches_xt(rel)
            if chain:
                errors.append(f"{rel}: reaches xtensor through {' -> '.join(chain)} (only data/ may use xtensor)")
        if layer_of(rel) in RANK and (layer_of(rel) not in ("env", "collect") or rel in MUJOCO_FREE_ENV):
            chain = reaches_mj(rel)
            if chain:
                errors.append(f"{rel}: reaches MuJoCo through {' -> '.join(chain)} (only env/ and collect/ may, "
                              "and not the MuJoCo-free env headers)")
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
        "mujoco in env": ({"otdf/env/m.hpp": "#include <mujoco/mujoco.h>"}, 0),
        "mujoco through env": ({"otdf/env/m.hpp": "#include <mujoco/mujoco.h>",
                                "otdf/io/c.hpp": '#include "otdf/env/m.hpp"'}, 1),
        "mujoco in a mujoco-free env header": ({"otdf/env/m.hpp": "#include <mujoco/mujoco.h>",
                                                "otdf/env/episodes.hpp": '#include "otdf/env/m.hpp"'}, 1),
    }
    return planted.run_cases(cases, check)


if __name__ == "__main__":
    planted.main(check, selftest, "layer violation", "layers ok: every include points to its own folder or a lower layer")
