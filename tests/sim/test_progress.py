"""Progress off a terminal: plain lines with done/total, elapsed, ETA and failures, at least
every 10 s or every 5 %; driven by a fake clock (no timing in the test)."""

from __future__ import annotations

import io
import re

import pytest

from sim.progress import INTERVAL_S, Progress, format_duration

LINE = re.compile(r"^\[(?P<desc>[^\]]+)\] (?P<done>\d+)/(?P<total>\d+) \w+ \(\d+ %\), elapsed "
                  r"(?P<elapsed>\S+), ETA (?P<eta>\S+), (?P<failed>\d+) failed")


class FakeClock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


def _lines(buf: io.StringIO) -> list[re.Match]:
    out = [LINE.match(ln) for ln in buf.getvalue().splitlines()]
    assert all(out), buf.getvalue()
    return out


def test_every_five_percent_a_line_with_done_total_eta_and_failures():
    buf, clock = io.StringIO(), FakeClock()
    p = Progress(200, "campaign", "run", file=buf, tty=False, clock=clock)
    for k in range(1, 201):
        clock.now += 0.01                      # 2 s in all: the 10 s rule never fires
        p.update(1, failed=int(k % 50 == 0))
    p.close()
    lines = _lines(buf)
    assert [int(m["done"]) for m in lines] == list(range(10, 201, 10))
    assert all(int(m["total"]) == 200 and m["desc"] == "campaign" for m in lines)
    assert [int(m["failed"]) for m in lines][-1] == 4
    assert int(lines[4]["failed"]) == 1              # the 50th run failed
    # after 100 runs in 1 s, 100 remain: 1 s more
    assert lines[9]["eta"] == "1s" and lines[9]["elapsed"] == "1s"
    assert lines[-1]["eta"] == "0s"


def test_a_slow_job_writes_at_least_every_ten_seconds():
    buf, clock = io.StringIO(), FakeClock()
    p = Progress(10_000, "run", "step", file=buf, tty=False, clock=clock)
    for _ in range(40):                        # 40 steps, 3 s each: far below 5 %
        clock.now += 3.0
        p.update()
    lines = _lines(buf)
    assert [int(m["done"]) for m in lines] == [4, 8, 12, 16, 20, 24, 28, 32, 36, 40]
    assert lines[0]["elapsed"] == "12s"
    # 4 steps in 12 s, 9996 left: 8h19m48s
    assert lines[0]["eta"] == format_duration(9996 * 3.0) == "8h19m"
    assert INTERVAL_S == 10.0


def test_a_growing_total_and_steps_done_elsewhere():
    buf, clock = io.StringIO(), FakeClock()
    p = Progress(10, "capability dynamic", "run", file=buf, tty=False, clock=clock, initial=4)
    clock.now += 6.0
    p.set(6, total=20, failed=1, note="4 from disk")
    lines = buf.getvalue().splitlines()
    assert lines[-1].startswith("[capability dynamic] 6/20 runs (30 %)")
    assert lines[-1].endswith("1 failed, 4 from disk")
    assert "ETA 42s" in lines[-1]            # 2 runs done here in 6 s, 14 left


def test_quiet_writes_nothing_and_close_writes_the_last_state():
    buf = io.StringIO()
    with Progress(100, "run", "step", enabled=False, file=buf, tty=False) as p:
        p.update(100)
    assert buf.getvalue() == ""
    buf, clock = io.StringIO(), FakeClock()
    p = Progress(1000, "run", "step", file=buf, tty=False, clock=clock)
    p.update(3)                               # below 5 % and 10 s: no line yet
    assert buf.getvalue() == ""
    p.close()
    assert _lines(buf)[-1]["done"] == "3"
    p.update(5)                               # closed: silent
    assert len(buf.getvalue().splitlines()) == 1


def test_on_a_terminal_a_bar():
    buf = io.StringIO()
    p = Progress(10, "campaign", "run", file=buf, tty=True)
    p.set(5, failed=2)
    p.close()
    text = buf.getvalue()
    assert "\r" in text and "[campaign]" in text and "2 failed" in text
    assert not LINE.search(text)


@pytest.mark.parametrize("seconds, text", [(None, "?"), (float("nan"), "?"), (0.4, "0s"),
                                           (59.6, "1m00s"), (3725, "1h02m")])
def test_format_duration(seconds, text):
    assert format_duration(seconds) == text
