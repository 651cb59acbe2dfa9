#!/usr/bin/env python3
"""Keeps the agent code of the `otdf` program in the translation units that compile it once.

The agent types (algo/otdf.hpp with the IQL, TD3+BC and CQL backbones and the CVAE) take most
of the program's compile time. Only the files of AGENT_UNITS may reach their headers, directly
or through other headers; every other .cpp of examples/otdf and examples/python sees a run's
agent through run_policy.hpp.
docs/architecture.md ("The otdf program") states the rule.

Usage: check_program_includes.py INCLUDE_DIR EXAMPLES_DIR   exit 1 and one line per violation
       check_program_includes.py --selftest                   the checker catches planted cases
"""
import os
import re

import planted

AGENT_HEADERS = ("otdf/algo/otdf.hpp", "otdf/rl/iql.hpp", "otdf/rl/td3bc.hpp", "otdf/rl/cql.hpp",
                 "otdf/behavior/cvae.hpp")
# The translation units that instantiate the agents (agents.cpp) and train them (cmd_train.cpp).
AGENT_UNITS = {"otdf/agents.cpp", "otdf/cmd_train.cpp"}
PROGRAM_DIRS = ("otdf", "python")
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"', re.M)


def resolve(name, including_dir, include_dir):
    """The file a quoted include names: next to the includer first, then include/."""
    for base in (including_dir, include_dir):
        path = os.path.normpath(os.path.join(base, name))
        if os.path.isfile(path):
            return path
    local = os.path.join(os.path.dirname(including_dir), "otdf", name)  # python/ sees examples/otdf
    return os.path.normpath(local) if os.path.isfile(local) else None


def agent_chain(path, include_dir, memo, stack=()):
    """The include chain from `path` to the first agent-layer header, or None."""
    if path in memo:
        return memo[path]
    if path in stack:
        return None
    memo[path] = None
    text = open(path, encoding="utf-8").read()
    for name in INCLUDE.findall(text):
        if name in AGENT_HEADERS:
            memo[path] = [name]
            return memo[path]
        dep = resolve(name, os.path.dirname(path), include_dir)
        if dep is None:
            continue
        sub = agent_chain(dep, include_dir, memo, stack + (path,))
        if sub:
            memo[path] = [os.path.basename(dep)] + sub
            return memo[path]
    return None


def check(include_dir, examples_dir):
    errors, memo = [], {}
    for sub in PROGRAM_DIRS:
        folder = os.path.join(examples_dir, sub)
        if not os.path.isdir(folder):
            continue
        for f in sorted(os.listdir(folder)):
            rel = f"{sub}/{f}"
            if not f.endswith(".cpp") or rel in AGENT_UNITS:
                continue
            chain = agent_chain(os.path.join(folder, f), include_dir, memo)
            if chain:
                errors.append(f"examples/{rel}: reaches the agent code through {' -> '.join(chain)} "
                              "(use run_policy.hpp / run_dir.hpp; agents are compiled in agents.cpp)")
    return errors


def selftest():
    clean = {"include/otdf/core/a.hpp": "", "include/otdf/algo/otdf.hpp": "",
             "examples/otdf/run_policy.hpp": '#include "otdf/core/a.hpp"',
             "examples/otdf/training.hpp": '#include "otdf/algo/otdf.hpp"',
             "examples/otdf/agents.cpp": '#include "training.hpp"',
             "examples/otdf/cmd_eval.cpp": '#include "run_policy.hpp"'}
    cases = {
        "clean": (clean, 0),
        "a command through training.hpp": ({**clean, "examples/otdf/cmd_eval.cpp": '#include "training.hpp"'}, 1),
        "a command directly": ({**clean, "examples/otdf/cmd_plot.cpp": '#include "otdf/rl/iql.hpp"'}, 1),
        "the python module": ({**clean, "examples/python/py_train.cpp": '#include "training.hpp"'}, 1),
        "a header of the layer that is no agent": ({**clean, "include/otdf/rl/transition_buffer.hpp": "",
            "examples/otdf/cmd_demo.cpp": '#include "otdf/rl/transition_buffer.hpp"'}, 0),
        "an agent through a library header": ({**clean, "include/otdf/io/config.hpp": '#include "otdf/algo/otdf.hpp"',
            "examples/otdf/cmd_plot.cpp": '#include "otdf/io/config.hpp"'}, 1),
    }
    return planted.run_cases(cases, lambda root: check(os.path.join(root, "include"), os.path.join(root, "examples")))


if __name__ == "__main__":
    planted.main(check, selftest, "violation", "program includes ok: only agents.cpp and cmd_train.cpp compile agent code")
