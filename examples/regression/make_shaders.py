"""Make examples/regression/shaders: my app's copy of three phongpack variants, made by
``phongpack export`` with my app's names and the output stage (my exposure).

For each of gouraud, phong and blinn-phong this runs

    phongpack export VARIANT --out examples/regression/shaders --option output \
        --rename u_eye=uCameraPos --rename u_light_count=uNumLights --rename u_exposure=uExposure

which writes VARIANT.vert, VARIANT.frag and VARIANT.toml (the program table that cases.toml and
test_my_shaders.py name, so my names are written once, here). The checked-in copy is regenerated
and compared by tests/test_examples.py (and ``phongpack export --check`` says the same), so it
cannot drift from the pack.

    python examples/regression/make_shaders.py            # rewrite examples/regression/shaders
    python examples/regression/make_shaders.py OUT_DIR    # or write the nine files elsewhere
"""

from __future__ import annotations

import sys
from pathlib import Path

from phongpack.cli import main as phongpack

HERE = Path(__file__).resolve().parent
VARIANTS = ("gouraud", "phong", "blinn-phong")
FILES = tuple(f"{v}.{s}" for v in VARIANTS for s in ("vert", "frag", "toml"))
#: Our name -> my app's (what every program table of the copy records).
RENAMES = {"u_eye": "uCameraPos", "u_light_count": "uNumLights", "u_exposure": "uExposure"}


def export_args(variant: str, out: Path) -> list[str]:
    """The ``phongpack export`` arguments that make ``variant``'s three files in ``out``."""
    args = ["export", variant, "--out", str(out), "--option", "output", "--overwrite"]
    for ours, mine in RENAMES.items():
        args += ["--rename", f"{ours}={mine}"]
    return args


def main(argv: list[str]) -> int:
    """Write the nine files into argv[0] (default: shaders/ beside this script)."""
    out = Path(argv[0]) if argv else HERE / "shaders"
    for variant in VARIANTS:
        code = phongpack(export_args(variant, out))
        if code:
            return code
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
