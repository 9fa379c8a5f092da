"""Build BLASFEO and HPIPM for this CPU's SIMD level into the project's cache (optional).

It never downloads: name the source trees, checked out at the versions the CasADi wheel links
(BLASFEO 0.1.4.2 and the HPIPM of its date; docs/nmpc.md, "Host-built BLASFEO and HPIPM")::

    python benchmarks/host_blas.py --blasfeo-src /work/src/blasfeo --hpipm-src /work/src/hpipm
    python benchmarks/host_blas.py ... --target HASWELL      # or SKYLAKE_X (AVX-512)

Then ``solver_bench.py`` runs ``generated_rti_hpipm_host`` (the generated hpipm RTI linked to
them) beside the wheel's; ``codegen.CompileOptions(host_blas=DIR)`` links any generated solver
to them. Prints the build's directory; exit status 2 with one line on bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from codegen import hostblas  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blasfeo-src", required=True, help="BLASFEO source tree")
    ap.add_argument("--hpipm-src", required=True, help="HPIPM source tree")
    ap.add_argument("--target", default=None, choices=sorted(hostblas.TARGETS),
                    help="default: the best this CPU runs")
    ap.add_argument("--cache-dir", default=None)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    try:
        out = hostblas.build(args.blasfeo_src, args.hpipm_src, args.target, args.cache_dir,
                             jobs=args.jobs)
    except (ValueError, RuntimeError) as exc:
        print(f"host_blas: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
