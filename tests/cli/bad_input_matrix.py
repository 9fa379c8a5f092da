"""The bad-input matrix: every case a user can get wrong, generated from tables, over
the ``vereniki`` command line (in-process through :func:`sim.cli.main`) and the library API.

A CLI case passes when ``main`` returns 2, prints exactly one stderr line ``vereniki: error:``,
no traceback, and that line names the parameter; it never reaches a simulation or a campaign
(both are replaced by a sentinel that counts a *silent acceptance*). An API case passes when
the call raises ``ValueError`` or ``TypeError`` whose message names the parameter. Every case
runs under a hang guard.

Run as a script for the summary figure::

    python tests/cli/bad_input_matrix.py
"""

from __future__ import annotations

import contextlib
import io
import math
import signal
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from unittest import mock

from model import Platform, PowerCurve, VerenikiParams
from model.validation import coerce_setting, parse_bool
from ocp.classical.mbpid import MBPIDConfig
from ocp.interface import parse_setting_value
from sim.cli import capability as capability_cli
from sim.cli import commands, main
from sim.environment import make_environment
from sim.sensors import make_sensor
from sim.simulate import simulate
from sim.study import CampaignConfig
from sim.study.capability import CapabilityConfig, IntensityRelation, SeaState
from sim.tasks import get_task

#: Seconds a case may take before it counts as a hang (generous: a case is milliseconds).
HANG_S = 30

#: Scratch files the cases point at (made by :func:`scratch`).
SCRATCH = Path(tempfile.gettempdir()) / "vereniki-bad-input-matrix"


@dataclass(frozen=True)
class Case:
    """One bad input: ``argv`` for the CLI, or ``call`` for the API; ``names``: any of these
    in the message names the parameter; ``leak``: a library field the CLI's line must not say
    (it names the flag instead)."""

    label: str
    names: tuple
    argv: tuple = ()
    call: object = None
    kind: str = field(default="cli")
    leak: str = ""


# -- tables --------------------------------------------------------------------------------------

#: Not numbers at all, or not finite: every numeric option rejects these.
NOT_NUMBERS = ("abc", "", "nan", "inf", "-inf", "1e400", "1,2")

#: Per numeric option of ``run``: values out of range, and the names a message may use.
RUN_NUMERIC = {
    "--t-final": (("0", "-5", "1e10", "1e300", "86401"), ("--t-final", "t_final")),
    "--mass-factor": (("0", "-1", "1e300", "0.01", "11"), ("--mass-factor", "mass_factor")),
    "--current": (("-1", "2", "1e300"), ("--current", "current_speed")),
    "--hs": (("-1", "3", "1e300"), ("--hs", "hs")),
    "--tp": (("-1", "0"), ("--tp", "tp")),
    "--wind": (("-1", "8", "1e300"), ("--wind", "wind_speed")),
    "--seed": (("-1", "1.5"), ("--seed",)),
    "--fail-at": (("-1", "1e300", "86401"), ("--fail-at",)),
    "--detect-after": (("-1", "1e300"), ("--detect-after",)),
}

#: Per numeric option of the study commands.
CAMPAIGN_NUMERIC = {
    "--t-final": (("0", "1e10", "1e300"), ("--t-final", "t_final")),
    "--seeds": (("0", "-1", "1001", "1.5"), ("--seeds",)),
    "--seed": (("-1",), ("--seed",)),
    "--jobs": (("0", "-2"), ("--jobs",)),
    "--match-dmax": (("0", "-1"), ("--match-dmax", "match_dmax")),
}

#: ``--mass-increases`` of robustness/reproduce: the schema's keys need a plain decimal.
MASS_INCREASES = ("0,0.00001", "0,1e20", "-0.1", "0,10", "0.12345", "abc", "nan")

#: ``run --set``: (setting, the name the message must give).
RUN_SETTINGS = (("parasitic=maybe", "parasitic"), ("parasitic=2", "parasitic"),
                ("parasitic=-1", "parasitic"), ("parasitic=0.5", "parasitic"),
                ("bogus=1", "bogus"), ("kp=abc", "kp"), ("kp=nan", "kp"), ("kp=-1,1,1", "kp"),
                ("noequals", "noequals"), ("=1", "=1"))

#: Controllers cheap to build (the settings are checked by building one before the run).
CHEAP_CONTROLLERS = ("mbpid", "lmpc", "bs")

#: Campaign ``--set``: (setting, name).
CAMPAIGN_SETTINGS = (("mbpid.bogus=1", "bogus"), ("zzz.kp=1", "zzz"),
                     ("mbpid.parasitic=maybe", "parasitic"), ("mbpid.parasitic=2", "parasitic"),
                     ("mbpid=1", "mbpid=1"), (".kp=1", ".kp=1"), ("mbpid.kp=abc", "kp"),
                     ("lmpc.kp=1", "lmpc"))

#: Unknown names of the name-taking options.
NAMES = (("run", "--task", "C", "task"), ("run", "--controller", "nope", "controller"),
         ("run", "--sensor", "sonar", "sensor"), ("run", "--allocation", "magic", "--allocation"),
         ("compare", "--task", "C", "task"), ("compare", "--controllers", ",", "--controllers"),
         ("compare", "--environment", "storm", "environment"),
         ("compare", "--sensor", "sonar", "sensor"), ("disturbances", "--task", "C", "task"),
         ("codegen", "--solver", "magic", "--solver"))

#: Contradictions and missing pieces: (argv, name).
CONTRADICTIONS = ((("run", "--calm", "--hs", "1"), "--hs"),
                  (("run", "--calm", "--wind", "1"), "--wind"),
                  (("compare", "--calm", "--environment", "sea"), "--calm"),
                  (("compare", "--retry-failed"), "--retry-failed"),
                  (("disturbances", "--calm"), "--calm"),
                  (("disturbances", "--duration", "0"), "--duration"),
                  (("disturbances", "--duration", "1e9"), "--duration"),
                  (("compare", "--task", "A", "--match-dmax", "1"), "--match-dmax"),
                  (("frobnicate",), "frobnicate"), ((), "command"),
                  (("run", "--bogus-option"), "--bogus-option"),
                  (("compare", "--env-set", "bogus=1"), "bogus"),
                  (("compare", "--env-set", "hs=abc"), "hs"),
                  (("run", "--task", "B", "--fail-jet", "D"), "--fail-jet"),
                  (("run", "--task", "B", "--fail-jet", "A", "--fail-at", "600"), "--fail-at"),
                  (("run", "--task", "B", "--fail-jet", "A", "--t-final", "10", "--fail-at",
                    "20"), "--fail-at"),
                  (("run", "--task", "B", "--fail-at", "5"), "--fail-jet"),
                  (("run", "--task", "B", "--detect-after", "2"), "--fail-jet"),
                  (("capability", "--dynamic", "--failure", "later"), "--failure"),
                  (("capability", "--dynamic", "--failure", "transient", "--settling-time", "0"),
                   "--settling-time"))

#: Mistyped names: (argv, the suggestion the line must make).
SUGGESTIONS = ((("runn",), "did you mean run?"),
               (("run", "--contoller", "mbpid"), "did you mean --controller?"),
               (("run", "--t-finale", "3"), "did you mean --t-final?"),
               (("compare", "--controlers", "mbpid"), "did you mean --controllers?"),
               (("run", "--controller", "nmcp"), "did you mean nmpc?"),
               (("run", "--controller", "MBPD"), "did you mean mbpid?"),
               (("run", "--task", "stepp"), "did you mean step?"),
               (("run", "--allocation", "pinvv"), "did you mean pinv?"),
               (("run", "--sensor", "gsp"), "did you mean gps?"),
               (("run", "--controller", "mbpid", "--set", "kpp=1"), "did you mean kp?"),
               (("run", "--controller", "nmpc", "--set", "r_angel=1"), "did you mean r_angle?"),
               (("compare", "--task", "B", "--controllers", "mbpid,nmcp"), "did you mean nmpc?"),
               (("compare", "--task", "B", "--controllers", "mbpid", "--set", "mbpid.kpp=1"),
                "did you mean kp?"),
               (("compare", "--task", "BB", "--controllers", "mbpid"), "did you mean B?"),
               (("list", "--settings", "nmcp"), "did you mean nmpc?"),
               (("codegen", "--solver", "fatropp"), "did you mean fatrop?"),
               (("capability", "--cases", "intact,jet_A_faild"), "did you mean jet_A_failed?"))

#: Library fields that must not leak where the user typed a flag: (argv, the flag, the field).
FLAG_NAMES = ((("run", "--task", "B", "--current", "1"), "--current", "current_speed="),
              (("run", "--task", "B", "--calm", "--current", "1"), "--current", "current="),
              (("run", "--task", "B", "--hs", "5"), "--hs", "hs="),
              (("run", "--task", "B", "--wind", "9"), "--wind", "wind_speed="),
              (("capability", "--current", "1.5"), "--current", "current_speed_m_s"),
              (("capability", "--directions", "400"), "--directions", "directions_deg"),
              (("capability", "--utilisation", "2"), "--utilisation", "utilisation_limit"),
              (("capability", "--dynamic", "--footprint-radius", "0"), "--footprint-radius",
               "footprint_radius_m"),
              (("capability", "--dynamic", "--duration", "0"), "--duration", "duration_s"),
              (("capability", "--wave-spectrum", "jonswapp"), "--wave-spectrum",
               "wave_spectrum="),
              (("compare", "--task", "B", "--controllers", "mbpid", "--dask", "nonsense:x"),
               "--dask", "dask="))

#: Power-curve files: (name, content, the message's fragment).
POWER_CURVES = (("binary.csv", b"\xff\xfe\x00\x01", "--power-curve"),
                ("noheader.csv", b"1,2\n3,4\n5,6\n7,8\n", "--power-curve"),
                ("short.csv", b"thrust_N,power_W\n0,0\n1,1\n", "--power-curve"),
                ("text.csv", b"thrust_N,power_W\na,b\nc,d\ne,f\ng,h\n", "--power-curve"),
                ("decreasing.csv", b"thrust_N,power_W\n3,0\n2,1\n1,2\n0,3\n", "--power-curve"))

#: Output directories that cannot take a result: (path under SCRATCH or absolute, commands).
OUTPUTS = (("a_file.txt", ("run", "compare", "robustness", "disturbances")),
           ("/proc/x", ("run", "compare", "disturbances")),
           ("a_file.txt/sub", ("run", "compare")))


#: ``capability``: options out of range, and the names a message may use.
CAPABILITY_NUMERIC = {
    "--directions": (("400", "-10", "0,0", "360"), ("--directions", "directions_deg")),
    "--direction-step": (("0", "-5", "400"), ("--direction-step", "direction_step_deg")),
    "--utilisation": (("0", "-1", "1.5"), ("--utilisation", "utilisation_limit")),
    "--current": (("-0.1", "1.5", "1e300"), ("--current", "current_speed_m_s")),
    "--thrust-loss": (("0", "-0.5", "1.1"), ("--thrust-loss", "thrust_loss")),
    "--jobs": (("0",), ("--jobs",)),
}
#: ``capability --dynamic``: the footprint and timing options.
CAPABILITY_DYNAMIC = {
    "--footprint-radius": (("0", "-1"), ("--footprint-radius", "footprint_radius_m")),
    "--heading-tolerance": (("0", "181"), ("--heading-tolerance", "heading_tolerance_deg")),
    "--duration": (("0", "-1", "1e300"), ("--duration", "duration_s")),
    "--settling-time": (("-1", "5000"), ("--settling-time", "settling_time_s")),
    "--seeds": (("0", "-1", "1001", "1.5"), ("--seeds", "seeds")),
    "--seed-pass-fraction": (("0", "-0.5", "1.5"), ("--seed-pass-fraction", "seed_pass_fraction")),
}
#: Relationship files of ``capability --relation``: (name, content).
RELATIONS = (("rel_binary.csv", b"\xff\xfe\x00\x01"),
             ("rel_noheader.csv", b"0,1,0,1\n1,2,0,1\n"),
             ("rel_short.csv", b"beaufort,wind_speed_m_s,hs_m,tp_s\n0,1,0,1\n"),
             ("rel_text.csv", b"beaufort,wind_speed_m_s,hs_m,tp_s\n0,1,0,1\n1,a,0,1\n"),
             ("rel_negative.csv", b"beaufort,wind_speed_m_s,hs_m,tp_s\n0,1,0,1\n1,2,-1,1\n"),
             ("rel_decreasing.csv", b"beaufort,wind_speed_m_s,hs_m,tp_s\n0,2,0,1\n1,1,0,1\n"),
             ("rel_gap.csv", b"beaufort,wind_speed_m_s,hs_m,tp_s\n0,1,0,1\n2,2,0,1\n"))


def capability_cases() -> list[Case]:
    """The ``capability`` command's cases (CLI and API)."""
    out = []
    for opt, (bad, names) in CAPABILITY_NUMERIC.items():
        for v in NOT_NUMBERS[:4] + bad:
            out.append(Case(f"capability {opt} {v!r}", names, ("capability", f"{opt}={v}")))
    for opt, (bad, names) in CAPABILITY_DYNAMIC.items():
        for v in NOT_NUMBERS[:2] + bad:
            out.append(Case(f"capability --dynamic {opt} {v!r}", names,
                            ("capability", "--dynamic", f"{opt}={v}")))
    out += [Case("capability --dynamic --controller nope", ("controller",),
                 ("capability", "--dynamic", "--controller", "nope")),
            Case("capability --controller lmpc (no --dynamic)", ("--controller",),
                 ("capability", "--controller", "lmpc")),
            Case("capability --wave-spectrum storm", ("--wave-spectrum",),
                 ("capability", "--wave-spectrum", "storm")),
            Case("capability --directions 0 --direction-step 10", ("--direction-step",),
                 ("capability", "--directions", "0", "--direction-step", "10")),
            Case("capability --out a_file.txt", ("--out", "out="),
                 ("capability", "--out", _out("a_file.txt")))]
    for fname, _ in RELATIONS + (("rel_missing.csv", b""),):
        out.append(Case(f"capability --relation {fname}", ("relation",),
                        ("capability", "--relation", str(SCRATCH / fname))))
    api = [("CapabilityConfig(directions_deg=())", ("directions_deg",),
            lambda: CapabilityConfig(directions_deg=())),
           ("CapabilityConfig(directions_deg=(400,))", ("directions_deg",),
            lambda: CapabilityConfig(directions_deg=(400.0,))),
           ("CapabilityConfig(utilisation_limit=0)", ("utilisation_limit",),
            lambda: CapabilityConfig(utilisation_limit=0.0)),
           ("CapabilityConfig(current_speed_m_s=-1)", ("current_speed_m_s",),
            lambda: CapabilityConfig(current_speed_m_s=-1.0)),
           ("CapabilityConfig(controllers=('nope',))", ("controller",),
            lambda: CapabilityConfig(controllers=("nope",))),
           ("CapabilityConfig(cases=())", ("cases",), lambda: CapabilityConfig(cases=())),
           ("CapabilityConfig(cases=('jet_D_failed',))", ("cases",),
            lambda: CapabilityConfig(cases=("jet_D_failed",))),
           ("CapabilityConfig(dynamic=True)", ("controllers",),
            lambda: CapabilityConfig(dynamic=True)),
           ("IntensityRelation.from_file(missing)", ("relation",),
            lambda: IntensityRelation.from_file(SCRATCH / "rel_missing.csv")),
           ("IntensityRelation.default().at(-1)", ("wind_speed_m_s",),
            lambda: IntensityRelation.default().at(-1.0)),
           ("SeaState(hs_m=-1)", ("hs_m",), lambda: SeaState(1.0, -1.0, 5.0, 0.1))]
    out += [Case(label, names, call=call, kind="api") for label, names, call in api]
    return out

def scratch() -> Path:
    """The scratch files the cases point at (a file for ``--out``, the power curves)."""
    SCRATCH.mkdir(parents=True, exist_ok=True)
    (SCRATCH / "a_file.txt").write_text("not a directory\n")
    for name, content, _ in POWER_CURVES:
        (SCRATCH / name).write_bytes(content)
    for name, content in RELATIONS:
        (SCRATCH / name).write_bytes(content)
    return SCRATCH


def _out(path: str) -> str:
    return path if path.startswith("/") else str(SCRATCH / path)


def cli_cases() -> list[Case]:
    """Every CLI case of the tables."""
    out = []
    for opt, (bad, names) in RUN_NUMERIC.items():
        for v in NOT_NUMBERS + bad:
            out.append(Case(f"run {opt} {v!r}", names, ("run", "--task", "B", f"{opt}={v}")))
    for opt, (bad, names) in CAMPAIGN_NUMERIC.items():
        for v in NOT_NUMBERS[:4] + bad:
            out.append(Case(f"compare {opt} {v!r}", names,
                            ("compare", "--task", "B", "--controllers", "mbpid", f"{opt}={v}")))
    for cmd in ("robustness", "reproduce"):
        for v in MASS_INCREASES:
            out.append(Case(f"{cmd} --mass-increases {v}", ("mass_increases", "--mass-increases"),
                            (cmd, "--task", "B", "--controllers", "mbpid",
                             f"--mass-increases={v}")))
    for ctrl in CHEAP_CONTROLLERS:
        for s, name in RUN_SETTINGS:
            out.append(Case(f"run --controller {ctrl} --set {s}", (name,),
                            ("run", "--task", "B", "--controller", ctrl, "--set", s)))
    for cmd in ("compare", "parasitic", "robustness"):
        for s, name in CAMPAIGN_SETTINGS:
            out.append(Case(f"{cmd} --set {s}", (name,),
                            (cmd, "--task", "B", "--controllers", "mbpid", "--set", s)))
    for cmd, opt, v, name in NAMES:
        out.append(Case(f"{cmd} {opt} {v}", (name,), (cmd, opt, v)))
    for argv, name in CONTRADICTIONS:
        out.append(Case(" ".join(argv) or "(nothing)", (name,), argv))
    for argv, suggestion in SUGGESTIONS:
        out.append(Case(" ".join(argv), (suggestion,), argv))
    for argv, flag, field_ in FLAG_NAMES:
        out.append(Case(" ".join(argv), (flag,), argv, leak=field_))
    for fname, _, frag in POWER_CURVES + (("missing.csv", b"", "--power-curve"),):
        out.append(Case(f"run --power-curve {fname}", (frag,),
                        ("run", "--task", "B", "--power-curve", str(SCRATCH / fname))))
    out.append(Case("run --power-curve <dir>", ("--power-curve",),
                    ("run", "--task", "B", "--power-curve", str(SCRATCH))))
    for path, cmds in OUTPUTS:
        for cmd in cmds:
            extra = ("--controller", "mbpid") if cmd == "run" else (
                () if cmd == "disturbances" else ("--controllers", "mbpid"))
            out.append(Case(f"{cmd} --out {path}", ("--out",),
                            (cmd, "--task", "B", *extra, "--out", _out(path))))
    return out


def _params_case(name: str, value) -> Case:
    return Case(f"VerenikiParams({name}={value!r})", (name,),
                call=lambda: VerenikiParams(**{name: value}), kind="api")


def api_cases() -> list[Case]:
    """Every API case of the tables."""
    out = []
    fields = [f for f in VerenikiParams.__dataclass_fields__.values() if f.init]
    for f in fields:
        for v in ("x", math.nan, math.inf, None):
            out.append(_params_case(f.name, v))
    for name, v in (("C_a", 1e9), ("rho", 1e-9), ("m", -1.0), ("J_min", 0.0), ("J_min", 3e4),
                    ("a_parasitic", -1.0), ("m_a_paper", 1.0), ("H_uc", 0.1)):
        out.append(_params_case(name, v))
    api = [("VerenikiParams().replace(bogus=1)", ("bogus",),
            lambda: VerenikiParams().replace(bogus=1)),
           ("with_mass_factor(1e300)", ("mass_factor",),
            lambda: VerenikiParams().with_mass_factor(1e300)),
           ("with_mass_factor(-1)", ("mass_factor",),
            lambda: VerenikiParams().with_mass_factor(-1))]
    sim_args = [("task", 3), ("task", None), ("task", "C"), ("controller", None),
                ("controller", 3), ("controller", "nope"), ("environment", "sea"),
                ("sensor", "gps"), ("mass_factor", 1e300), ("mass_factor", 0.0),
                ("mass_factor", "x"), ("t_final", 1e10), ("t_final", -1.0), ("t_final", "x"),
                ("plant_dt", 0.0), ("seed", -1), ("seed", 1.5), ("power_curve", "x.csv"),
                ("power_curve", 3), ("params", {}), ("controller_settings", "kp=1"),
                ("progress", 3)]
    for name, v in sim_args:
        kw = {"task": "B", "controller": "mbpid", name: v}
        api.append((f"simulate({name}={v!r})", (name,), lambda kw=kw: simulate(**kw)))
    camp = [("t_final", 1e10), ("mass_increases", (0.0, 1e-5)), ("mass_increases", (1e20,)),
            ("seeds", 0), ("tasks", ("C",)), ("settings", {"zzz": {"kp": 1.0}}),
            ("environment", "storm"), ("sensor", "sonar"), ("match_dmax", -1.0)]
    for name, v in camp:
        kw = {"studies": ("robustness",), "tasks": ("B",), "controllers": ("mbpid",), name: v}
        label_names = {"mass_increases": ("mass_increases",), "tasks": ("task",),
                       "settings": ("zzz",)}.get(name, (name,))
        api.append((f"CampaignConfig({name}={v!r})", label_names,
                    lambda kw=kw: CampaignConfig(**kw)))
    api += [("parse_bool('maybe')", ("parasitic",), lambda: parse_bool("parasitic", "maybe")),
            ("parse_bool(2)", ("parasitic",), lambda: parse_bool("parasitic", 2)),
            ("coerce_setting(dt='abc')", ("dt",), lambda: coerce_setting(MBPIDConfig, "dt", "abc")),
            ("parse_setting_value('nan')", ("nan",), lambda: parse_setting_value("nan")),
            ("parse_setting_value(3)", ("3",), lambda: parse_setting_value(3)),
            ("make_environment('storm')", ("storm",), lambda: make_environment("storm")),
            ("make_sensor('sonar')", ("sonar",), lambda: make_sensor("sonar", Platform())),
            ("PowerCurve('missing.csv')", ("power_curve",), lambda: PowerCurve("missing.csv")),
            ("Task.with_duration(1e300)", ("t_final",),
             lambda: get_task("B").with_duration(1e300))]
    out += [Case(label, names, call=call, kind="api") for label, names, call in api]
    return out


def all_cases() -> list[Case]:
    scratch()
    return cli_cases() + api_cases() + capability_cases()


# -- running a case ------------------------------------------------------------------------------

class WouldRun(Exception):
    """Raised by the sentinels that replace the simulation and the campaign."""


class Hang(BaseException):  # not caught as an ordinary error by the code under test
    pass


def _sentinel(*args, **kwargs):
    raise WouldRun


def _alarm(signum, frame):
    raise Hang


def run_case(case: Case) -> tuple[str, str]:
    """``(outcome, detail)``: outcome ``"ok"`` or what went wrong (``"traceback"``,
    ``"hang"``, ``"accepted"``, ``"exit code"``, ``"lines"``, ``"unnamed"``, ``"wrong type"``)."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(HANG_S)
    try:
        return _run(case)
    except Hang:
        return "hang", case.label
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _run(case: Case) -> tuple[str, str]:
    if case.kind == "api":
        try:
            case.call()
        except (ValueError, TypeError) as exc:
            msg = str(exc)
            if not any(n in msg for n in case.names):
                return "unnamed", f"{case.label}: {msg}"
            return "ok", msg
        except Exception as exc:  # noqa: BLE001 - the wrong type is what we count
            return "wrong type", f"{case.label}: {type(exc).__name__}: {exc}"
        return "accepted", case.label
    err, outp = io.StringIO(), io.StringIO()
    with contextlib.ExitStack() as stack:
        for name in ("simulate", "run_campaign", "make_workers"):
            stack.enter_context(mock.patch.object(commands, name, _sentinel))
        stack.enter_context(mock.patch.object(capability_cli, "run_capability", _sentinel))
        stack.enter_context(contextlib.redirect_stderr(err))
        stack.enter_context(contextlib.redirect_stdout(outp))
        try:
            code = main(list(case.argv))
        except WouldRun:
            return "accepted", case.label
        except Exception as exc:  # noqa: BLE001 - an escaped exception is a traceback
            return "traceback", f"{case.label}: {type(exc).__name__}: {exc}"
    text = err.getvalue()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if "Traceback" in text:
        return "traceback", f"{case.label}: {text}"
    if code != 2:
        return "exit code", f"{case.label}: exit {code}: {text}"
    if len(lines) != 1 or not lines[0].startswith("vereniki: error: "):
        return "lines", f"{case.label}: {text!r}"
    if not any(n in lines[0] for n in case.names):
        return "unnamed", f"{case.label}: {lines[0]}"
    if case.leak and case.leak in lines[0]:       # the library's field, not the flag typed
        return "unnamed", f"{case.label}: {lines[0]} (says {case.leak})"
    return "ok", lines[0]


def summary(results: Counter, n: int, lost: int) -> str:
    """The issue's figure: ``N cases, 0 tracebacks, 0 hangs, ... 0 lost results``."""
    return (f"{n} cases, {results['traceback']} tracebacks, {results['hang']} hangs, "
            f"{results['wrong type']} wrong exception types, {results['exit code']} wrong exit "
            f"codes, {results['lines']} not one line, {results['unnamed']} messages not naming "
            f"the parameter, {results['accepted']} silent acceptances, {lost} lost results")


def lost_results() -> int:
    """A short real ``vereniki run`` whose output directory fails at the summary file, after
    the run: 1 if its result is not found complete in the fallback directory it names, else 0."""
    out = SCRATCH / "failing_out"
    simulate_module = sys.modules["sim.run_record"]
    real = simulate_module.atomic_write

    def flaky(path, writer, binary=False):
        if path.parent == out and path.suffix == ".json":
            raise OSError(28, "No space left on device")
        return real(path, writer, binary)

    err = io.StringIO()
    with mock.patch.object(simulate_module, "atomic_write", flaky), \
            contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        main(["run", "--task", "B", "--controller", "mbpid", "--t-final", "1", "--calm",
              "--no-plots", "--out", str(out), "--name", "taskB_mbpid", "--quiet", "--overwrite"])
    named = [w.split(" instead")[0].rsplit(" ", 1)[-1] for w in err.getvalue().splitlines()
             if "the results go to" in w]
    ok = len(named) == 1 and all((Path(named[0]) / f"taskB_mbpid.{ext}").is_file()
                                 for ext in ("json", "npz"))
    return 0 if ok else 1


def main_script(argv=None) -> int:
    cases = all_cases()
    counts: Counter = Counter()
    for case in cases:
        outcome, detail = run_case(case)
        counts[outcome] += 1
        if outcome != "ok":
            print(f"  {outcome}: {detail}")
    lost = lost_results()
    print(summary(counts, len(cases) + 1, lost))
    return 0 if counts["ok"] == len(cases) and not lost else 1


if __name__ == "__main__":
    sys.exit(main_script())
