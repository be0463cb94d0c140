"""Compare before.py's picture with phongpack's: coverage must be equal and linear RGB within TOL.

    python examples/porting/compare.py out/before.npy out/after.npy

Prints the max abs error; exit status 0 when within TOL, 1 when not, 2 when a file is unreadable.
"""
import sys

import numpy as np

TOL = 1e-4


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: compare.py BEFORE.npy AFTER.npy", file=sys.stderr)
        return 2
    try:
        before, after = (np.load(path) for path in argv)
    except (OSError, ValueError) as exc:
        print(f"compare.py: {exc}", file=sys.stderr)
        return 2
    if before.shape != after.shape:
        print(f"compare.py: the images differ in size: {before.shape} and {after.shape}", file=sys.stderr)
        return 1
    # GL's alpha is the interpolated diffuse alpha (a rounding below 1 in places): compare coverage.
    covered = before[..., 3] > 0
    mismatch = int((covered != (after[..., 3] > 0)).sum())
    error = float(np.abs(before[..., :3] - after[..., :3])[covered].max()) if covered.any() else 0.0
    print(f"max abs error {error:.3g} (tolerance {TOL:g}); coverage differs at {mismatch} pixels")
    return 0 if covered.any() and mismatch == 0 and error <= TOL else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
