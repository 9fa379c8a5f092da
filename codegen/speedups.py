"""Rewrites of generated C that make CasADi's ``hpipm`` glue cheaper, with the same results.

CasADi 3.8.2's generated ``casadi_hpipm_solve`` spends a fifth of its time outside hpipm's
interior point (the benchmark OCP's QP, N = 40, on the host-built libraries: 0.19 of 0.72 ms
per call, timed inside the generated C on one recorded step). It scatters the QP's sparse
matrices into hpipm's blocks with ``casadi_project``, a pass over every column of the whole
Jacobian per block type (five for the Jacobian, three for the Hessian), and it allocates and
creates hpipm's QP, solution, argument and workspace structures on every call. Two rewrites,
each a :class:`codegen.rewrite.Fixup` (part of the cache key), applied where CasADi's hpipm glue
is in the C:

``hpipm-gather-maps``
    ``casadi_project`` reads through a gather map per pair of sparsities (``y[k] =
    x[map[k]]``, 0 where ``x`` has no entry), made on first use and kept per thread: the same
    values in the same places.
``hpipm-persistent-workspace``
    hpipm's structures are created on a thread's first call of a QP (keyed by the QP's stage
    sizes, a static array of its generated function) and then reused, as acados reuses its
    QP memory: every call sets all the QP's data (``d_ocp_qp_set_all``), and hpipm's solver
    resets its own state when it starts.

The results are bit for bit those of the code they replace (tested on a small QP and measured on
the benchmark OCP's closed loop: 150 steps, the same states and commands), and the benchmark's
generated real-time iteration is 10-15 % faster with them (0.99 against 0.87 ms per call, one
recorded step, back to back). Both keep their memory for the life of the thread (a few hundred
kB per QP), from the C library's heap: ``(malloc)`` is called by name, so that a ``malloc``
macro around the generated code (the exported controller's per-call pool,
``ocp/nmpc/export/templates/vn_pool.h``) never holds memory that outlives a call. A compiler
without C11's ``_Thread_local`` compiles the original code; C without CasADi's hpipm glue is
left alone, and C with the glue but not the code a rewrite expects raises
:class:`codegen.CodegenFixupError`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import casadi as ca

from .errors import CodegenFixupError
from .rewrite import Fixup

__all__ = ["HPIPM_GATHER_MAPS", "HPIPM_PERSISTENT_WORKSPACE", "SPEEDUPS"]

#: CasADi's hpipm glue in the C (a C without it is left alone: a speed-up is no fix).
_HPIPM_TRIGGER = r"int casadi_hpipm_solve\(struct casadi_hpipm_data\* d,"

_PROJECT_HEAD = ("void casadi_project(const casadi_real* x, const casadi_int* sp_x, "
                 "casadi_real* y, const casadi_int* sp_y, casadi_real* w) {")

_GATHER = r"""/* codegen rewrite hpipm-gather-maps: sparse projections through gather maps */
#if defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
#define CASADI_PROJECT_MAPS 64
struct casadi_project_map { const casadi_int *sp_x, *sp_y; casadi_int *map; };
static _Thread_local struct casadi_project_map casadi_project_maps[CASADI_PROJECT_MAPS];
static _Thread_local int casadi_project_nmaps = 0;
static const casadi_int* casadi_project_map_of(const casadi_int* sp_x, const casadi_int* sp_y) {
  int k;
  casadi_int ncol, i, el, el_x, *map;
  const casadi_int *colind_x, *row_x, *colind_y, *row_y;
  for (k=0; k<casadi_project_nmaps; ++k) {
    if (casadi_project_maps[k].sp_x==sp_x && casadi_project_maps[k].sp_y==sp_y) {
      return casadi_project_maps[k].map;
    }
  }
  if (casadi_project_nmaps==CASADI_PROJECT_MAPS) return 0;
  ncol = sp_x[1];
  colind_x = sp_x+2; row_x = sp_x + 2 + ncol+1;
  colind_y = sp_y+2; row_y = sp_y + 2 + sp_y[1]+1;
  map = (casadi_int*) (malloc)((colind_y[sp_y[1]] + 1)*sizeof(casadi_int));
  if (!map) return 0;
  for (i=0; i<ncol; ++i) {
    el_x = colind_x[i];
    for (el=colind_y[i]; el<colind_y[i+1]; ++el) {
      while (el_x<colind_x[i+1] && row_x[el_x]<row_y[el]) el_x++;
      map[el] = (el_x<colind_x[i+1] && row_x[el_x]==row_y[el]) ? el_x : -1;
    }
  }
  casadi_project_maps[casadi_project_nmaps].sp_x = sp_x;
  casadi_project_maps[casadi_project_nmaps].sp_y = sp_y;
  casadi_project_maps[casadi_project_nmaps].map = map;
  casadi_project_nmaps++;
  return map;
}
#endif
"""

_GATHER_BODY = r"""
#if defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
  /* rows sorted within each column (CasADi's sparsity); in place: the loop below */
  const casadi_int* map = x==y ? 0 : casadi_project_map_of(sp_x, sp_y);
  if (map) {
    casadi_int k, nnz_y = sp_y[2+sp_y[1]];
    for (k=0; k<nnz_y; ++k) y[k] = map[k]>=0 ? x[map[k]] : 0;
    return;
  }
#endif"""


def _gather_maps(text: str, path: Path, settings: Mapping) -> str:
    if text.count(_PROJECT_HEAD) != 1:
        raise CodegenFixupError(
            f"codegen rewrite 'hpipm-gather-maps' (CasADi {ca.__version__}): the pattern "
            f"{_PROJECT_HEAD!r} is not in {path} once; this CasADi generates other code, so "
            "the rewrite needs revisiting (see codegen/speedups.py)")
    return text.replace(_PROJECT_HEAD, _GATHER + _PROJECT_HEAD + _GATHER_BODY)


#: The allocations and creations of ``casadi_hpipm_solve``, in order: the dimensions (before
#: their ``d_ocp_qp_dim_set_all``), the QP, then the solution, argument and workspace.
_CREATE = (
    ("    int dim_size = d_ocp_qp_dim_memsize(p->N);\n"
     "\t  void *dim_mem = malloc(dim_size);\n"
     "    struct d_ocp_qp_dim dim;\n"
     "\t  d_ocp_qp_dim_create(p->N, &dim, dim_mem);\n"),
    ("    int qp_size = d_ocp_qp_memsize(&dim);\n"
     "    void *qp_mem = malloc(qp_size);\n"
     "    struct d_ocp_qp qp;\n"
     "    d_ocp_qp_create(&dim, &qp, qp_mem);\n"),
    ("    int qp_sol_size = d_ocp_qp_sol_memsize(&dim);\n"
     "    void *qp_sol_mem = malloc(qp_sol_size);\n"
     "    struct d_ocp_qp_sol qp_sol;\n"
     "    d_ocp_qp_sol_create(&dim, &qp_sol, qp_sol_mem);\n"
     "    int ipm_arg_size = d_ocp_qp_ipm_arg_memsize(&dim);\n"
     "    void *ipm_arg_mem = malloc(ipm_arg_size);\n"
     "    struct d_ocp_qp_ipm_arg myarg;\n"
     "    d_ocp_qp_ipm_arg_create(&dim, &myarg, ipm_arg_mem);\n"
     "    memcpy(&myarg, &p->hpipm_options, sizeof(struct d_ocp_qp_ipm_arg));\n"
     "    int ipm_size = d_ocp_qp_ipm_ws_memsize(&dim, &myarg);\n"
     "    void *ipm_mem = malloc(ipm_size);\n"
     "    struct d_ocp_qp_ipm_ws workspace;\n"
     "    d_ocp_qp_ipm_ws_create(&dim, &myarg, &workspace, ipm_mem);\n"),
)
_SOLVE_HEAD = ("int casadi_hpipm_solve(struct casadi_hpipm_data* d, const double** arg, "
               "double** res, casadi_int* iw, double* w) {")
#: hpipm's objects in the solve, each used through its address only.
_OBJECTS = ("dim", "qp", "qp_sol", "myarg", "workspace")

_WORKSPACE = r"""/* codegen rewrite hpipm-persistent-workspace: hpipm's structures made once per thread */
#if defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
#define CASADI_HPIPM_CACHE 8
struct casadi_hpipm_mem {
  const int* key;
  struct d_ocp_qp_dim dim;
  struct d_ocp_qp qp;
  struct d_ocp_qp_sol qp_sol;
  struct d_ocp_qp_ipm_arg myarg;
  struct d_ocp_qp_ipm_ws workspace;
};
static _Thread_local struct casadi_hpipm_mem casadi_hpipm_mems[CASADI_HPIPM_CACHE];
static _Thread_local int casadi_hpipm_nmem = 0;
static struct casadi_hpipm_mem* casadi_hpipm_mem_of(const struct casadi_hpipm_prob* p) {
  int k;
  struct casadi_hpipm_mem* m;
  void *dim_mem, *qp_mem, *sol_mem, *arg_mem, *ws_mem;
  for (k=0; k<casadi_hpipm_nmem; ++k) {
    if (casadi_hpipm_mems[k].key==p->nx) return casadi_hpipm_mems+k;
  }
  if (casadi_hpipm_nmem==CASADI_HPIPM_CACHE) return 0;
  m = casadi_hpipm_mems + casadi_hpipm_nmem;
  dim_mem = (malloc)(d_ocp_qp_dim_memsize(p->N));
  if (!dim_mem) return 0;
  d_ocp_qp_dim_create(p->N, &m->dim, dim_mem);
  d_ocp_qp_dim_set_all((int*) (p->nx), (int*) (p->nu), (int*) (p->nbx), (int*) (p->nbu),
    (int*) (p->ng), (int*) (p->ns), &m->dim);
  qp_mem = (malloc)(d_ocp_qp_memsize(&m->dim));
  sol_mem = (malloc)(d_ocp_qp_sol_memsize(&m->dim));
  arg_mem = (malloc)(d_ocp_qp_ipm_arg_memsize(&m->dim));
  if (!qp_mem || !sol_mem || !arg_mem) return 0;
  d_ocp_qp_create(&m->dim, &m->qp, qp_mem);
  d_ocp_qp_sol_create(&m->dim, &m->qp_sol, sol_mem);
  d_ocp_qp_ipm_arg_create(&m->dim, &m->myarg, arg_mem);
  memcpy(&m->myarg, &p->hpipm_options, sizeof(struct d_ocp_qp_ipm_arg));
  ws_mem = (malloc)(d_ocp_qp_ipm_ws_memsize(&m->dim, &m->myarg));
  if (!ws_mem) return 0;
  d_ocp_qp_ipm_ws_create(&m->dim, &m->myarg, &m->workspace, ws_mem);
  m->key = p->nx;
  casadi_hpipm_nmem++;
  return m;
}
#define CASADI_HPIPM_MEM(p) casadi_hpipm_mem_of(p)
#else
struct casadi_hpipm_mem {
  struct d_ocp_qp_dim dim;
  struct d_ocp_qp qp;
  struct d_ocp_qp_sol qp_sol;
  struct d_ocp_qp_ipm_arg myarg;
  struct d_ocp_qp_ipm_ws workspace;
};
#define CASADI_HPIPM_MEM(p) ((struct casadi_hpipm_mem*) 0)
#endif
"""

#: The dimensions' creation becomes: the thread's structures, else made here as before.
_PERSISTENT_START = """    struct casadi_hpipm_mem local, *hm = CASADI_HPIPM_MEM(p);
    struct d_ocp_qp_dim* dim_p = hm ? &hm->dim : &local.dim;
    struct d_ocp_qp* qp_p = hm ? &hm->qp : &local.qp;
    struct d_ocp_qp_sol* qp_sol_p = hm ? &hm->qp_sol : &local.qp_sol;
    struct d_ocp_qp_ipm_arg* myarg_p = hm ? &hm->myarg : &local.myarg;
    struct d_ocp_qp_ipm_ws* workspace_p = hm ? &hm->workspace : &local.workspace;
    void *dim_mem = 0, *qp_mem = 0, *qp_sol_mem = 0, *ipm_arg_mem = 0, *ipm_mem = 0;
    if (!hm) {
      dim_mem = malloc(d_ocp_qp_dim_memsize(p->N));
      d_ocp_qp_dim_create(p->N, dim_p, dim_mem);
    }
"""
_PERSISTENT_QP = """    if (!hm) {
      qp_mem = malloc(d_ocp_qp_memsize(dim_p));
      d_ocp_qp_create(dim_p, qp_p, qp_mem);
    }
"""
_PERSISTENT_REST = """    if (!hm) {
      qp_sol_mem = malloc(d_ocp_qp_sol_memsize(dim_p));
      d_ocp_qp_sol_create(dim_p, qp_sol_p, qp_sol_mem);
      ipm_arg_mem = malloc(d_ocp_qp_ipm_arg_memsize(dim_p));
      d_ocp_qp_ipm_arg_create(dim_p, myarg_p, ipm_arg_mem);
    }
    memcpy(myarg_p, &p->hpipm_options, sizeof(struct d_ocp_qp_ipm_arg));
    if (!hm) {
      ipm_mem = malloc(d_ocp_qp_ipm_ws_memsize(dim_p, myarg_p));
      d_ocp_qp_ipm_ws_create(dim_p, myarg_p, workspace_p, ipm_mem);
    }
"""


def _persistent_workspace(text: str, path: Path, settings: Mapping) -> str:
    missing = [p for p in (_SOLVE_HEAD, *_CREATE) if text.count(p) != 1]
    if missing:
        raise CodegenFixupError(
            f"codegen rewrite 'hpipm-persistent-workspace' (CasADi {ca.__version__}): the "
            f"pattern {missing[0]!r} is not in {path} once; this CasADi generates other hpipm "
            "code, so the rewrite needs revisiting (see codegen/speedups.py)")
    start = text.index(_SOLVE_HEAD)
    end = text.index("\n}\n", start) + 3
    body = text[start:end]
    for old, new in zip(_CREATE, (_PERSISTENT_START, _PERSISTENT_QP, _PERSISTENT_REST),
                        strict=True):
        body = body.replace(old, new)
    # every other use takes the address of the object: now the pointer (free(0) does nothing)
    body = re.sub(r"&(" + "|".join(_OBJECTS) + r")\b(?!_)", r"\1_p", body)
    left = re.findall(r"\b(?:struct d_ocp_qp\w* (?:" + "|".join(_OBJECTS) + r");)", body)
    if left:
        raise CodegenFixupError(
            f"codegen rewrite 'hpipm-persistent-workspace': {left[0]!r} is still declared in "
            f"{path}; the rewrite needs revisiting (see codegen/speedups.py)")
    return text[:start] + _WORKSPACE + body + text[end:]


HPIPM_GATHER_MAPS = Fixup(
    name="hpipm-gather-maps", revision=2, casadi_versions=("3.8.2",),
    trigger=_HPIPM_TRIGGER, apply=_gather_maps)

HPIPM_PERSISTENT_WORKSPACE = Fixup(
    name="hpipm-persistent-workspace", revision=2, casadi_versions=("3.8.2",),
    trigger=_HPIPM_TRIGGER, apply=_persistent_workspace)

#: The rewrites, in the order they are applied (after the bug fix-ups).
SPEEDUPS: tuple[Fixup, ...] = (HPIPM_GATHER_MAPS, HPIPM_PERSISTENT_WORKSPACE)
