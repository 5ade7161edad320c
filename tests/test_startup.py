"""A fresh process pays only for what it uses (imports are measured in benchmarks, checked here)."""

from __future__ import annotations

import json
import subprocess
import sys

PROBE = """
import json, sys
{code}
heavy = ["numpy", "numba", "scipy", "scipy.linalg", "matplotlib", "rich", "typer"]
print(json.dumps({{name: name in sys.modules for name in heavy}}))
"""


def loaded_after(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE.format(code=code)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_symcontrol_loads_nothing_heavy():
    assert not any(loaded_after("import symcontrol").values())


def test_building_and_solving_a_model_loads_neither_scipy_nor_plotting():
    loaded = loaded_after("""
import numpy as np
import symcontrol as sc
from symcontrol.specs.spec import Reach
from symcontrol.synthesis.solve import synthesize
def f(x, u):
    return (u[0],)
system = sc.ControlSystem(f, 1, 1)
model = sc.SymbolicModel.growth_bound(system, sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1))),
                                      sc.Box([0], [6]), 1.0, np.array([[-1.0], [1.0]]), 1.5, integrator=sc.RK4(4),
                                      integration_margin=sc.NoMargin())   # RK4 is exact for x' = u
assert synthesize(model, Reach(sc.Box([3.5], [5.5]))).n_winning == 5   # outside the two target cells
""")
    assert loaded["numba"] and not loaded["scipy.linalg"] and not loaded["matplotlib"] and not loaded["rich"]


def test_numba_linear_algebra_still_works_after_the_quick_start():
    loaded = loaded_after("""
import numpy as np
from numba import njit
import symcontrol.kernels
@njit
def inner(a, b):
    return np.dot(a, b)
assert inner(np.ones(3), np.arange(3.0)) == 3.0
""")
    assert loaded["scipy.linalg"]


def test_a_fresh_process_loads_the_generated_kernel_from_the_disk_cache(tmp_path):
    """The kernel generated for a user's f is compiled once; later processes load it (no compilation)."""
    code = """
import json, os
import numpy as np
import symcontrol as sc
from symcontrol.kernels import generated
def f(x, u):
    return (-x[0] + u[0] * x[1], -x[1] * 0.5 + u[0])
model = sc.SymbolicModel.growth_bound(sc.ControlSystem(f, 2, 1), sc.GrowthBound.metzler(np.array([[0.0, 1.0], [0.0, 0.0]])),
                                      sc.Box([-1, -1], [1, 1]), 0.1, np.array([[-1.0], [1.0]]), 0.2, integrator=sc.RK4(10))
(module,) = generated._MODULES.values()
print(json.dumps({"hits": sum(module.posts.stats.cache_hits.values()),
                  "misses": sum(module.posts.stats.cache_misses.values()), "file": module.__file__}))
"""
    env = {**__import__("os").environ, "SYMCONTROL_CACHE_DIR": str(tmp_path)}
    runs = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    assert runs[0]["misses"] == 1 and runs[0]["hits"] == 0          # compiled in the first process
    assert runs[1]["misses"] == 0 and runs[1]["hits"] == 1          # loaded in the second
    assert runs[0]["file"] == runs[1]["file"] and runs[0]["file"].startswith(str(tmp_path))
