"""``vereniki export``: the NMPC written out as a self-contained C project.

:func:`write_project` builds the NMPC's OCP for the settings (``mode="rti"`` unless given:
the deployable mode), generates the C of every Function the controller calls
(:func:`ocp.nmpc.export.functions.export_functions`, each as the Python NMPC's cached solver
is generated, so the same text), writes the constants of the config into ``vn_generated.h``
and copies the driver, the example, the build files and the solver libraries (with their
headers and licences) that the generated code links. Nothing of it needs Python or CasADi.
"""

from __future__ import annotations

import hashlib
import shutil
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from model import ND, NX, Platform, PowerCurve, VerenikiParams

from ...guard import ANGLE_WRAP_RAD, PlausibilityEnvelope
from ...interface import config_from_settings
from .. import codegen as nmpc_codegen
from .. import rti as nmpc_rti
from ..config import NMPCConfig
from ..controller import STATE_RANGE
from ..layout import NJ, NPW
from ..observer import DisturbanceEKF
from ..problem import NMPCProblem
from .functions import c_array, check_exportable, export_functions
from .readme import readme_text

__all__ = ["DEFAULT_SETTINGS", "ExportInfo", "config_summary", "export_config", "project_key",
           "write_project"]

#: What an export sets unless told otherwise: the real-time iteration, on generated solvers
#: (whatever ``VERENIKI_NMPC_CODEGEN`` says: the export is generated C).
DEFAULT_SETTINGS = {"mode": "rti", "codegen": True}
#: The project's own files: template -> path in the project.
TEMPLATES = {"vereniki_nmpc.h": "include/vereniki_nmpc.h", "vereniki_nmpc.c": "src/vereniki_nmpc.c",
             "vn_pool.c": "src/vn_pool.c", "vn_pool.h": "src/vn_pool.h",
             "vn_pool_impl.h": "src/vn_pool_impl.h", "replay.c": "examples/replay.c"}
#: Per wheel library: the headers of it the generated C includes (globs under include/).
HEADERS = {"hpipm": ("hpipm_*.h",), "blasfeo": ("blasfeo*.h", "d_blas*.h", "s_blas*.h"),
           "fatrop": ("fatrop",)}
#: Bytes of the solvers' pool (the generated hpipm asks for about 0.3 MB per QP).
POOL_BYTES = 8 << 20


@dataclass(frozen=True)
class ExportInfo:
    """What :func:`write_project` wrote.

    Attributes
    ----------
    out : pathlib.Path
        The project's directory.
    config : NMPCConfig
        The exported NMPC's settings.
    functions : dict
        Role -> generated C file (relative to ``out``).
    libraries : tuple of str
        The solver libraries copied into ``lib/`` (``hpipm``, ``blasfeo``, ``fatrop``).
    source_bytes : int
        Size of ``src/`` and ``include/`` [bytes].
    """

    out: Path
    config: NMPCConfig
    functions: dict
    libraries: tuple
    source_bytes: int


def export_config(settings: dict | None = None) -> NMPCConfig:
    """The NMPC config of an export: :data:`DEFAULT_SETTINGS` under ``settings`` (checked as
    ``vereniki run --set`` checks them), refused when the export cannot reproduce it."""
    cfg = config_from_settings(NMPCConfig, {**DEFAULT_SETTINGS, **(settings or {})})
    check_exportable(cfg)
    return cfg


def _template(name: str) -> str:
    return resources.files(__package__).joinpath("templates", name).read_text()


def _generated_header(ocp: NMPCProblem, ekf: DisturbanceEKF | None, roles: dict) -> str:
    cfg, p = ocp.config, ocp.params
    env = PlausibilityEnvelope()
    nz = NX + ND                    # the EKF's state: the platform's and the disturbance
    p0 = (np.concatenate([ekf._measurement_std(), 0.5 * ekf.d_max]) ** 2 if ekf is not None
          else np.ones(nz))
    q = ekf.q_diag if ekf is not None else np.zeros(nz)      # the prediction's process noise
    fns = " ".join(f"X({role}, {fn.name()})" for role, (_, fn) in roles.items())
    # every size and limit from where the Python controller reads it: a copy would drift
    defines = {
        "VN_N": ocp.N, "VN_NX": ocp.nx, "VN_NU": ocp.nu, "VN_ND": ND, "VN_NJ": NJ, "VN_NZ": nz,
        "VN_NW": ocp.nw, "VN_NG": ocp.ng, "VN_NPATH": ocp.n_path, "VN_NP": ocp.np, "VN_NPW": NPW,
        "VN_NQP": sum(nmpc_rti.qp_sizes(ocp)), "VN_SHIFT": cfg.shift,
        "VN_RTI_ITERATIONS": cfg.real_time_iterations,
        "VN_USE_ESTIMATED_STATE": int(cfg.use_estimated_state),
        "VN_HAS_OBSERVER": int(ekf is not None), "VN_RESCUE_NAME": f'"{cfg.cold_solver}"',
        "VN_J_MIN": repr(float(p.J_min)), "VN_J_MAX": repr(float(p.J_max)),
        "VN_DPHI_MAX": repr(float(ocp.dphi_max)),
        "VN_RTI_ACCEPT_VIOLATION": repr(float(cfg.rti_accept_violation)),
        "VN_RTI_LAST_VIOLATION": repr(float(cfg.rti_last_violation)),
        "VN_ACCEPT_VIOLATION": repr(float(cfg.accept_violation)),
        "VN_MAX_KKT": repr(float(cfg.max_kkt)), "VN_STATE_RANGE": repr(float(STATE_RANGE)),
        "VN_ANGLE_WRAP_RAD": repr(float(ANGLE_WRAP_RAD)),
        "VN_POOL_BYTES": f"((size_t) {POOL_BYTES})",
        "VN_ENV_POSITION_RADIUS": repr(env.position_radius), "VN_ENV_SPEED_MAX": repr(env.speed_max),
        "VN_ENV_YAW_RATE_MAX": repr(env.yaw_rate_max),
        "VN_ENV_ACCELERATION_MAX": repr(env.acceleration_max),
        "VN_ENV_YAW_ACCELERATION_MAX": repr(env.yaw_acceleration_max),
        "VN_ENV_ANGLE_MAX": repr(env.angle_max), "VN_ENV_THRUST_MARGIN": repr(env.thrust_margin),
    }
    arrays = {"VN_X_SCALE": ocp.x_scale, "VN_U_SCALE": ocp.u_scale, "VN_U_LOWER": ocp.u_lower,
              "VN_U_UPPER": ocp.u_upper, "VN_POSE_WEIGHTS": ocp.pose_weights, "VN_P0_DIAG": p0,
              "VN_Q_DIAG": q}
    lines = ["/* Written by vereniki export: the exported NMPC's sizes and constants. */",
             "#ifndef VN_GENERATED_H", "#define VN_GENERATED_H", "#include <math.h>",
             "#include <stddef.h>"]
    lines += [f"#define {k} {v}" for k, v in defines.items()]
    lines.append(f"#define VN_FUNCTIONS(X) {fns}")
    lines += [f"static const double {k}[{np.size(v)}] = {c_array(v)};" for k, v in arrays.items()]
    lines.append("#endif")
    return "\n".join(lines) + "\n"


def _copy_libraries(out: Path, names: list) -> None:
    wheel = Path(nmpc_codegen.wheel_lib_dir())
    (out / "lib").mkdir(exist_ok=True)
    for name in names:
        files = sorted(wheel.glob(f"lib{name}.so*"), key=lambda f: len(f.name))
        real = files[-1]
        shutil.copy2(real, out / "lib" / real.name)
        for f in files[:-1]:        # the soname and the link name point at the one copy
            link = out / "lib" / f.name
            if link.is_symlink() or link.exists():
                link.unlink()
            link.symlink_to(real.name)
        for pattern in HEADERS.get(name, ()):
            for h in (wheel / "include").glob(pattern):
                dest = out / "third_party" / "include" / h.name
                dest.parent.mkdir(parents=True, exist_ok=True)
                if h.is_dir():
                    shutil.copytree(h, dest, dirs_exist_ok=True)
                else:
                    shutil.copy2(h, dest)
        lic = wheel / "include" / "licenses" / f"{name}-external"
        if lic.is_dir():
            shutil.copytree(lic, out / "licenses" / name, dirs_exist_ok=True)
    lic = wheel / "include" / "licenses" / "casadi"
    if lic.is_dir():
        shutil.copytree(lic, out / "licenses" / "casadi", dirs_exist_ok=True)


def write_project(out, settings: dict | None = None, params: VerenikiParams | None = None,
                  power_curve: PowerCurve | None = None) -> ExportInfo:
    """Write the C project of the NMPC with ``settings`` into the directory ``out``.

    Parameters
    ----------
    out : path-like
        The project's directory (created; the files of an export already there are replaced).
    settings : dict, optional
        NMPC settings as for ``vereniki run --set`` (:data:`DEFAULT_SETTINGS` under them).
    params : model.VerenikiParams, optional
        The controller's nominal platform (default the paper's).
    power_curve : model.PowerCurve, optional
        For the energy term (default the shipped curve).

    Raises
    ------
    ValueError
        For a setting that is not known or not exportable (:func:`export_config`).
    """
    cfg = export_config(settings)
    platform = Platform.shared(params if params is not None else VerenikiParams())
    ocp = NMPCProblem(platform, cfg, power_curve)
    ekf = DisturbanceEKF(platform, cfg.control_dt, cfg) if cfg.observer == "ekf" else None
    roles = export_functions(ocp, ekf)
    out = Path(out)
    src = out / "src"
    src.mkdir(parents=True, exist_ok=True)
    for sub in ("include", "examples", "lib"):
        (out / sub).mkdir(exist_ok=True)
    paths = nmpc_codegen.generate_sources(cfg, {name: fn for name, fn in roles.values()}, src)
    libs: list = []
    for path in paths.values():
        libs += [n for n in nmpc_codegen.wheel_libraries(path.read_text()) if n not in libs]
    (src / "vn_generated.h").write_text(_generated_header(ocp, ekf, roles))
    for name, dest in TEMPLATES.items():
        (out / dest).write_text(_template(name))
    cflags = " ".join(nmpc_codegen.compile_options(cfg).flags)
    link = " ".join(f"-l{n}" for n in libs)
    (out / "Makefile").write_text(_template("Makefile.in").replace("@CFLAGS@", cflags)
                                  .replace("@SOLVER_LIBS@", link))
    (out / "CMakeLists.txt").write_text(_template("CMakeLists.txt.in").replace("@CFLAGS@", cflags)
                                        .replace("@SOLVER_LIBS_CMAKE@", " ".join(libs)))
    _copy_libraries(out, libs)
    functions = {role: str(paths[name].relative_to(out)) for role, (name, _) in roles.items()}
    size = sum(f.stat().st_size for d in ("src", "include") for f in (out / d).rglob("*")
               if f.is_file())
    info = ExportInfo(out, cfg, functions, tuple(libs), size)
    (out / "README.md").write_text(readme_text(info, cflags))
    return info


def project_key(out, compiler: str = "") -> str:
    """A content hash of the project in ``out`` (its sources, build files and libraries) and
    the ``compiler``'s identity: what a build of it is a function of."""
    out = Path(out)
    h = hashlib.sha256(compiler.encode())
    built = {"lib/libvereniki_nmpc.so", "lib/libvereniki_nmpc_hooks.so", "examples/replay",
             "examples/replay_hooks", "README.md"}
    files = sorted(p for p in out.rglob("*") if p.is_file() and not p.is_symlink()
                   and p.suffix != ".o")
    for f in files:
        rel = f.relative_to(out).as_posix()
        if rel in built:
            continue
        h.update(rel.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def config_summary(cfg: NMPCConfig) -> dict:
    """The settings of an export that differ from the NMPC's defaults."""
    base = NMPCConfig(**DEFAULT_SETTINGS).to_dict()
    return {k: v for k, v in cfg.to_dict().items() if base.get(k) != v}

