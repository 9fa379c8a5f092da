"""Remake the images of the README and the docs: ``docs/images/run_taskA_mbpid.png`` (the
path-and-heading figure of ``vereniki run --task A --controller mbpid``, the CLI's defaults:
the realistic sea, the GPS/compass sensor, seed 0) and ``docs/images/platform.png`` (the
platform sketch of :mod:`sim.platform_sketch`).

    python docs/make_images.py

The run goes through the command itself (``sim.cli.main``) into a temporary directory, so the
image is what a user's first run writes.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

from sim.cli import main as vereniki
from sim.platform_sketch import plot_platform_sketch

IMAGES = Path(__file__).resolve().parent / "images"
RUN = ["run", "--task", "A", "--controller", "mbpid"]


def main() -> int:
    IMAGES.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        code = vereniki([*RUN, "--out", tmp])
        if code != 0:
            print(f"make_images: `vereniki {' '.join(RUN)}` exited {code}", file=sys.stderr)
            return code
        # the figure's name follows the run's file stem; take the one path figure it wrote
        (path_png,) = Path(tmp).glob("*_path.png")
        shutil.copyfile(path_png, IMAGES / "run_taskA_mbpid.png")
    plot_platform_sketch(IMAGES / "platform.png")
    print(f"written {IMAGES / 'run_taskA_mbpid.png'} and {IMAGES / 'platform.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
