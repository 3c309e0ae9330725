"""The compiled loop runs without numba's reference counting (quadrun.jit ``refcounts=False``), safely.

Three checks. Every compiled function the loop (``quadrun.sim.kernel.integrate``) reaches is marked
``refcounts=False``: an unmarked callee would be compiled with or without counting depending on which
caller compiled it first (numba inherits the flag), so the speed would depend on import order and on the
compile cache. No marked function returns an array: a counting caller would take the returned, uncounted
reference as its own and free the array while its owner still uses it. And (slow) the records of flights
compiled with and without reference counting are the same bits.
"""

from __future__ import annotations

import ast
import inspect
import os
import subprocess
import sys
import textwrap

import numba
import numpy as np
import pytest

from quadrun.sim import kernel


def _calls(dispatcher):
    """The compiled functions ``dispatcher``'s source calls (``f(...)`` and ``module.f(...)``), by name."""
    fn = dispatcher.py_func
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    found = {}
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        target = None
        if isinstance(node.func, ast.Name):
            target = fn.__globals__.get(node.func.id)
        elif isinstance(node.func, ast.Attribute) and isinstance(node.func.value, ast.Name):
            target = getattr(fn.__globals__.get(node.func.value.id), node.func.attr, None)
        if isinstance(target, numba.core.registry.CPUDispatcher):
            found[f"{target.py_func.__module__}.{target.__name__}"] = target
    return found


def _reachable(root):
    seen = {f"{root.py_func.__module__}.{root.__name__}": root}
    todo = [root]
    while todo:
        for name, d in _calls(todo.pop()).items():
            if name not in seen:
                seen[name] = d
                todo.append(d)
    return seen


def test_every_function_the_loop_calls_is_compiled_without_reference_counting():
    loop = _reachable(kernel.integrate)
    # the loop reaches the controller, both rotor models, the rigid body, the winds and the metrics
    assert {"quadrun.rotor.radial_inflow.rotor_speed", "quadrun.controller.backstepping.attitude_control_trig",
            "quadrun.wind.kernel.wind_step", "quadrun.sim.metrics.update_metrics"} <= set(loop)
    assert len(loop) > 30
    counting = sorted(name for name, d in loop.items() if d.targetoptions.get("_nrt", True))
    assert not counting, f"mark refcounts=False (quadrun.jit): {counting}"
    # the allocating wrapper counts (it owns the scratch it hands to integrate)
    assert kernel.run_steps.targetoptions.get("_nrt", True)


def _array_parameters(tree, params):
    """Parameters the function indexes or asks the shape of: its arrays (scalars are never indexed)."""
    arrays = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Subscript, ast.Attribute)) and isinstance(node.value, ast.Name):
            if node.value.id in params and (isinstance(node, ast.Subscript) or node.attr in ("shape", "size", "ndim")):
                arrays.add(node.value.id)
    return arrays


def _returns_array(node, arrays):
    """Whether a returned expression is (or contains) one of ``arrays`` or a view of one (``a[1:3]``, ``a[i]`` of 2-D)."""
    if isinstance(node, ast.Name):
        return node.id in arrays
    if isinstance(node, ast.Subscript):  # a[i] of a 1-D array is a scalar; a slice or a row is a view
        return _returns_array(node.value, arrays) and (
            isinstance(node.slice, ast.Slice) or (isinstance(node.slice, ast.Tuple)
                                                  and any(isinstance(e, ast.Slice) for e in node.slice.elts)))
    if isinstance(node, ast.Tuple):
        return any(_returns_array(e, arrays) for e in node.elts)
    return False


def _array_returns(fn):
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    arrays = _array_parameters(tree, set(inspect.signature(fn).parameters))
    return [node for node in ast.walk(tree)
            if isinstance(node, ast.Return) and node.value is not None and _returns_array(node.value, arrays)]


def test_no_function_without_reference_counting_returns_an_array():
    marked = {name: d for name, d in _reachable(kernel.integrate).items() if d.targetoptions.get("_nrt") is False}
    assert len(marked) > 30
    wrong = sorted(name for name, d in marked.items() if _array_returns(d.py_func))
    assert not wrong, f"returns an argument array (or a view of one) without reference counting: {wrong}"


def test_the_return_check_can_fail():
    def bad(x, out, n):
        out[0] = n
        return 1.0, out[0:3]

    def bad_row(tab, i):
        return tab[i, :]

    def good(x, out, n):
        out[0] = x
        return out[0], 2.0 * n, x

    assert _array_returns(bad) and _array_returns(bad_row) and not _array_returns(good)


_DUMP = """
import sys, numpy as np, quadrun
cases = [("static", "none", "straight"), ("radial_inflow", "dryden", "straight"),
         ("radial_inflow", "von_karman", "circle"), ("static", "shear", "straight"),
         ("radial_inflow", "field", "straight"), ("radial_inflow", "pod", "straight")]
out = {}
for aero, wind, path in cases:
    spec = quadrun.load_spec(data={"path": {"kind": path}, "aero": {"model": aero}, "wind": {"model": wind},
                                   "sim": {"duration": 20.0}})
    out[f"{aero}-{wind}-{path}"] = quadrun.simulate(spec).record
np.savez(sys.argv[1], **out)
"""


@pytest.mark.slow
def test_records_are_the_same_bits_with_and_without_reference_counting(tmp_path):
    """Compiles the loop twice (about a minute): QUADRUN_JIT_REFCOUNTS=1 counts references everywhere."""
    files = {}
    for flag in ("0", "1"):
        files[flag] = tmp_path / f"rec{flag}.npz"
        env = dict(os.environ, QUADRUN_JIT_REFCOUNTS=flag)
        subprocess.run([sys.executable, "-c", _DUMP, str(files[flag])], check=True, env=env)
    a, b = np.load(files["0"]), np.load(files["1"])
    assert sorted(a.files) == sorted(b.files) and len(a.files) == 6
    for name in a.files:
        assert a[name].shape == b[name].shape and a[name].shape[0] > 1000, name
        # bit for bit: the same floating-point operations in the same order (NaN payloads included)
        assert np.array_equal(a[name].view(np.uint64), b[name].view(np.uint64)), name
