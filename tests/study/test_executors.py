"""The process pool's abort: ending the workers while one sends a result must not hold the
process at exit (the pool's thread would wait for the rest of a half-sent message)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    import numpy as np
    from sim.study.engine.executors import Workers, process_pool

    flag = Path(sys.argv[1])

    def work(i):
        flag.touch()                  # the result is about to be sent
        return np.ones(8_000_000)     # 64 MB: its sending takes a while

    if __name__ == "__main__":
        workers = Workers("processes", 2, process_pool(2))
        futures = [workers.submit(work, i) for i in range(4)]
        while not flag.exists():
            time.sleep(0.001)
        time.sleep(float(sys.argv[2]))    # pickled by now, and in the middle of sending
        workers.close(abort=True)
        print("closed", flush=True)
""")


# after the worker's flag [s]: pickling the 64 MB takes about 0.1-0.2 s here; without the
# writing end closed, the process was held at exit in most such runs (0.2-0.5 s), never at
# 0.1 s or less
@pytest.mark.parametrize("delay", [0.2, 0.3, 0.5])
def test_an_abort_while_a_worker_sends_its_result_lets_the_process_exit(tmp_path, delay):
    script = tmp_path / "abort.py"
    script.write_text(SCRIPT)
    done = subprocess.run([sys.executable, str(script), str(tmp_path / "sending"), str(delay)],
                          cwd=ROOT, capture_output=True, text=True, timeout=60,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 0, done.stderr
    assert "closed" in done.stdout
