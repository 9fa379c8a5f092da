"""Settings shared by the whole test session.

The NMPC solves with its OCP generated to C by default, and the first use of a configuration
compiles for one to two minutes per solver. The closed-loop tests of the NMPC that the studies
run (``tests/ocp/test_nmpc.py``, ``tests/sim/test_commands.py``, the golden checks) ask for the
generated real-time iteration explicitly (``mode="rti", codegen=True``: one configuration,
compiled once per session and shared through the codegen cache), with the in-memory NMPC as a
second parametrisation; every other NMPC test builds many small configurations and runs them in
memory, which is the default set here (``tests/ocp/test_nmpc_codegen.py`` checks that the two
give the same solutions). A value set by the caller wins: ``VERENIKI_NMPC_CODEGEN=1 pytest``
runs every NMPC test on generated solvers.
"""

import os

os.environ.setdefault("VERENIKI_NMPC_CODEGEN", "0")
