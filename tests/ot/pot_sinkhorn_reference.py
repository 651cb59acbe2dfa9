#!/usr/bin/python3
"""Reference entropic plan from POT for tests/ot/test_sinkhorn_pot.cpp.

usage: pot_sinkhorn_reference.py IN OUT [METHOD]
IN  (whitespace-separated text): n m reg num_iter, then a (n values), b (m values), M (n*m values, row-major)
OUT: the n*m plan, row-major, one value per line (%.17g).
METHOD: 'sinkhorn_log' (default) or 'sinkhorn'. stopThr=0 so exactly num_iter iterations run.
Exit status 3 when POT cannot be imported (the test reports that as a failure).
"""
import sys

try:
    import numpy as np
    import ot
except ImportError as exc:  # pragma: no cover
    sys.stderr.write("pot_sinkhorn_reference.py: cannot import POT/numpy: %s\n" % exc)
    sys.exit(3)


def main():
    src, dst = sys.argv[1], sys.argv[2]
    method = sys.argv[3] if len(sys.argv) > 3 else "sinkhorn_log"
    with open(src) as fh:
        vals = np.array(fh.read().split(), dtype=np.float64)
    n, m, reg, iters = int(vals[0]), int(vals[1]), float(vals[2]), int(vals[3])
    a = vals[4:4 + n]
    b = vals[4 + n:4 + n + m]
    M = vals[4 + n + m:4 + n + m + n * m].reshape(n, m)
    P = ot.sinkhorn(a, b, M, reg, method=method, numItermax=iters, stopThr=0.0, warn=False)
    np.savetxt(dst, np.asarray(P).ravel(), fmt="%.17g")


if __name__ == "__main__":
    main()
