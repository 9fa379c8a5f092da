"""Settings shared by the whole test session.

The NMPC solves with its OCP generated to C by default, and the first use of a
configuration compiles for one to two minutes per solver. So that the suite stays inside its
time budget, the NMPC's tests run it in memory (same solutions: tests/ocp/test_nmpc_codegen.py checks
that, with the generated solvers it compiles itself, once per session). A value set by the caller
wins: ``VERENIKI_NMPC_CODEGEN=1 pytest`` runs every NMPC test on generated solvers.
"""

import os

os.environ.setdefault("VERENIKI_NMPC_CODEGEN", "0")
