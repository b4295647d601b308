"""Section ``coupled``: the coupled planner's cost against the rigid planner's, its stages, and the
simulator per GA generation.

float64, ``fast-line`` (the paper's arm, a 2 s rest-to-rest line, 41 samples, 1 s settle):

* ``flexgps.plan`` with ``deflection = "rigid"`` and ``"coupled"`` in the same process, each
  once to compile and then timed warm (the coupled plan is the rigid plan, then the
  whole-trajectory inversion, then the judge; the rigid plan's judge runs too);
  ``coupled_over_rigid`` = warm coupled / warm rigid (issue 11's target: ≤ 10);
* ``stages``: where a warm coupled plan spends its time. The coupled planner runs no GA on the
  coupled model: its GA generations are the rigid per-point GA's (``rigid.per_generation_us`` =
  the compiled GA + pattern-search call / the generations it ran, an upper bound: the pattern
  search is inside). ``cfg.planner_repeats`` more warm plans run with the planner's stage
  functions wrapped by timers (``time.perf_counter`` around each call, ``block_until_ready`` on
  the JAX results; restored afterwards): ``prepare``, the compiled rigid GA + pattern search
  (``Plan.run_time_s``), the inversion (its ``setup`` with the start simulation and the
  fine-grid path, and the compiled Levenberg–Marquardt ``solve``), the simulation of the
  samples' deflection (which the judge reuses), the judge, and ``other`` (host checks) = wall −
  those. Medians over the
  repeats, seconds.
* ``stages.solve``: the simulator's share of the Levenberg–Marquardt solve. The solve is one
  compiled program, so its parts are not timed inside it; each is compiled alone on the same
  arrays, in a loop of k calls whose inputs depend on the last output (:func:`looped`, as in the
  solver's loop), and timed per call as (T(k = 3) − T(k = 1)) / 2 (medians of ``cfg.repeats``):
  one simulation (the residual r(x)), one Jacobian ``jax.jacfwd`` of r (the simulator's
  2(n − 2) tangents), the acceptance step (5 vmapped simulations) and the non-simulator work of
  one trial (``algebra``: JᵀJ, Jᵀr and the damped D × D solve, on a random J of the same shape).
  From the solver's record, Jacobians = accepted steps (+1 when it stopped at ``no_descent``)
  and residuals = 1 + Jacobians + rejected steps. ``simulator_share`` = 1 − (residuals − 1) ·
  t_algebra / solve (the rest of the program, its loop and per-call cost included, counts as
  the simulator's). The counted estimate residuals · t_sim + Jacobians · t_jac + t_accept is
  reported beside it as a check (``counted_over_measured``), not as the figure: a Jacobian
  compiled alone has measured up to 2× its cost inside the solve (1.1–2.0 over runs on the
  shared 2-core machine). ``per_iteration_s`` = solve / Jacobians. The inversion's and the whole
  plan's shares add the timed simulations outside the solve (the start plan's, the
  deflection's, the judge's) to the solve's simulator time.
* the coupled simulator on the same grid for a population of trajectories in one vmapped call:
  what a GA generation would pay to score its population under the coupled model
  (``per_generation_s`` at population ``cfg.coupled_population``). A GA on the whole
  trajectory under the coupled model, flexgps against evosax, is section ``trajectory``
  (:mod:`benchmarks.trajectory_peer`).
"""

from __future__ import annotations

import contextlib
import importlib
import statistics
import time
import warnings
from typing import Any

import numpy as np

from benchmarks.config import Config
from benchmarks.timing import measure, per_step

SCENARIO = "fast-line"

#: The planner's stage functions timed in a warm coupled plan: (name, module, attribute, whether
#: the result holds JAX arrays to block on). Each is looked up by the caller through its module,
#: so replacing the module attribute times every call.
HOOKS = (
    ("prepare", "flexgps.planning._plan", "prepare", False),
    ("inversion", "flexgps.planning.inversion", "invert", False),
    ("inversion_setup", "flexgps.planning.inversion", "setup", False),
    ("start_simulation", "flexgps.planning.inversion", "_simulate", True),
    ("solve", "flexgps.planning.inversion", "_invert", True),
    # the inverted plan's simulation, w(L2, t_k) at the samples (the judge reuses it)
    ("sampled_deflection", "flexgps.planning._plan", "_coupled_simulation", False),
    ("judge", "flexgps.planning.coupled", "judge", False),
    ("simulate_calls", "flexgps.planning.coupled", "simulate_samples", True),
    ("fine_desired", "flexgps.planning.coupled", "fine_desired", False),
)


#: The disjoint stages of a plan's wall time (the rest is ``other``: host checks, bookkeeping).
KNOWN = ("prepare", "rigid_ga_ps", "inversion", "sampled_deflection", "judge")


def _quiet_plan(cfg: Config, deflection: str):
    import flexgps

    with warnings.catch_warnings():  # the rigid plan warns: it is off the path
        warnings.simplefilter("ignore", flexgps.PlanWarning)
        return flexgps.plan(SCENARIO, seed=0, deflection=deflection, **cfg.planner_overrides)


def _plan_times(cfg: Config) -> dict[str, Any]:
    out: dict[str, Any] = {}
    plans = {}
    for deflection in ("rigid", "coupled"):

        def call(deflection=deflection):
            return _quiet_plan(cfg, deflection)

        t0 = time.perf_counter()
        plans[deflection] = call()
        first = time.perf_counter() - t0
        warm = measure(call, repeats=cfg.planner_repeats, min_time_s=0.0, number=1)
        out[deflection] = {"first_s": first, "warm": warm}
    rigid, coupled = plans["rigid"].dynamics, plans["coupled"].dynamics
    warm = {d: out[d]["warm"]["median_s"] for d in ("rigid", "coupled")}
    out["coupled_over_rigid"] = warm["coupled"] / warm["rigid"]
    out["max_error_m"] = {"rigid": rigid.max_error_m, "coupled": coupled.max_error_m}
    out["residual_vibration_m"] = {
        "rigid": rigid.residual_vibration_m,
        "coupled": coupled.residual_vibration_m,
    }
    stage = plans["coupled"].inversion
    out["inversion"] = {
        "iterations": stage.iterations,
        "rejected": stage.rejected,
        "exit": stage.exit,
        "step_fraction": stage.step_fraction,
        "cost0": stage.cost0,  # J of the rigid start plan (1 by its normalisation)
        "cost": stage.cost,  # J after the solve
        "time_s": stage.time_s,  # the first plan's: includes the solve's compilation
    }
    out["theta"] = plans["coupled"].theta  # for the simulator population below
    out["t"] = plans["coupled"].t
    out["rigid_plan"] = plans["rigid"]  # the start of the solve timed in parts
    return out


@contextlib.contextmanager
def _stage_timers():
    """Replace the :data:`HOOKS` by timed wrappers; yields ``{name: [seconds per call]}``."""
    import jax

    records: dict[str, list[float]] = {h[0]: [] for h in HOOKS}
    saved = []
    try:
        for name, module, attr, blocks in HOOKS:
            mod = importlib.import_module(module)
            fn = getattr(mod, attr)

            def timed(*args, _fn=fn, _rec=records[name], _blocks=blocks, **kwargs):
                t0 = time.perf_counter()
                result = _fn(*args, **kwargs)
                if _blocks:
                    jax.block_until_ready(result)
                _rec.append(time.perf_counter() - t0)
                return result

            saved.append((mod, attr, fn))
            setattr(mod, attr, timed)
        yield records
    finally:
        for mod, attr, fn in reversed(saved):
            setattr(mod, attr, fn)


def looped(fn):
    """``(args, x, k) -> ()``: ``k`` (traced) calls of ``fn(*args, x)`` in one loop, each input
    depending on the previous output (nothing is hoisted), as the solve's loop calls them."""
    import jax
    import jax.numpy as jnp

    def loop(args, x, k):
        def body(_, acc):
            out = fn(*args, x + acc)
            return acc + 1e-30 * sum(jnp.sum(leaf) for leaf in jax.tree.leaves(out))

        return jax.lax.fori_loop(0, k, body, jnp.zeros((), x.dtype))

    return jax.jit(loop)


def _solve_parts(cfg: Config, rigid_plan) -> dict[str, Any]:
    """What the compiled solve repeats, each compiled in a loop and timed per call on the solve's
    own arrays (float64): ``(T(3 calls) − T(1 call)) / 2``, as the harness's per-step times."""
    import jax
    import jax.numpy as jnp

    from flexgps.planning import inversion

    sc = rigid_plan.scenario
    coef, g, target, _ = inversion.setup(sc, rigid_plan.t, rigid_plan.theta, rigid_plan.desired)
    tg, steps, jumps = inversion._traced_grid(g), g.steps, sc.dynamics.jumps
    x0 = target.theta[1:-1].ravel()

    def simulation(coef, tg, target, x):  # one residual: one simulation and its tip error
        return inversion._residual(coef, tg, steps, jumps, target, x)

    def jacobian(coef, tg, target, x):
        return jax.jacfwd(lambda x: simulation(coef, tg, target, x))(x)

    def accept(coef, tg, target, x):  # the acceptance step's 5 vmapped simulations
        return inversion._accept(coef, tg, steps, jumps, target, x0, x + 1e-4)

    def algebra(r, jac):  # one trial's normal equations and damped solve (no simulation)
        a = jac.T @ jac
        return jnp.linalg.solve(a + 1e-3 * jnp.diag(jnp.diag(a)), -(jac.T @ r))

    args = (coef, tg, target)
    m = jax.eval_shape(simulation, *args, x0).shape[0]  # residuals per simulation
    rng = np.random.default_rng(0)  # the algebra's cost does not depend on J's values
    r, jac = (jnp.asarray(rng.standard_normal(s)) for s in ((m,), (m, x0.shape[0])))
    programs = {
        "simulation": (simulation, args, x0),
        "jacobian": (jacobian, args, x0),
        "accept": (accept, args, x0),
        "algebra": (algebra, (r,), jac),
    }
    out: dict[str, Any] = {"genes": int(x0.shape[0]), "residuals_per_simulation": int(m)}
    for name, (fn, a, x) in programs.items():
        t0 = time.perf_counter()
        compiled = looped(fn).lower(a, x, 1).compile()
        compile_s = time.perf_counter() - t0
        t = {
            k: measure(
                lambda k=k, c=compiled, a=a, x=x: jax.block_until_ready(c(a, x, k)),
                repeats=cfg.repeats,
                min_time_s=cfg.min_time_s,
            )
            for k in (1, 3)
        }
        out[name] = {"compile_s": compile_s, "warm": per_step(t[3], t[1], 2), "alone": t[1]}
    return out


def _stages(cfg: Config, rigid_plan) -> dict[str, Any]:
    """The warm coupled plan's stages (module docstring), seconds, medians over repeats."""
    rows = []
    for _ in range(cfg.planner_repeats):
        with _stage_timers() as rec:
            t0 = time.perf_counter()
            plan = _quiet_plan(cfg, "coupled")
            wall = time.perf_counter() - t0
        row = {"wall": wall, "rigid_ga_ps": plan.run_time_s, **{k: sum(v) for k, v in rec.items()}}
        row["other"] = wall - sum(row[k] for k in KNOWN)
        rows.append(row)
        calls = {k: len(v) for k, v in rec.items()}
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    stage, ga = plan.inversion, plan.ga
    jacobians = stage.iterations + (stage.exit == "no_descent")
    residuals = 1 + jacobians + stage.rejected
    parts = _solve_parts(cfg, rigid_plan)
    t = {k: parts[k]["warm"]["median_s"] for k in ("simulation", "jacobian", "accept", "algebra")}
    counted = residuals * t["simulation"] + jacobians * t["jacobian"] + t["accept"]
    algebra = (residuals - 1) * t["algebra"]  # one per trial; J'J once per Jacobian: an upper bound
    share = 1.0 - algebra / med["solve"]
    sim_in_solve = share * med["solve"]
    sim_outside = med["start_simulation"] + med["simulate_calls"]
    generations = int(np.sum(ga.generations))
    return {
        "method": "stage functions wrapped by timers in warm plans; the solve's non-simulator "
        "algebra, and its simulations counted from its record, timed alone in compiled loops "
        "(module docstring)",
        "repeats": cfg.planner_repeats,
        "calls_per_plan": calls,
        "median_s": med,
        "rigid": {
            "points": int(ga.generations.shape[0]),
            "generations": generations,
            "per_generation_us": med["rigid_ga_ps"] / generations * 1e6,
        },
        "solve": {
            **parts,
            "iterations": stage.iterations,
            "rejected": stage.rejected,
            "exit": stage.exit,
            "jacobians": int(jacobians),
            "residuals": int(residuals),
            "jacobian_over_simulation": t["jacobian"] / t["simulation"],
            "per_iteration_s": med["solve"] / max(jacobians, 1),
            "per_iteration_modelled_s": t["jacobian"]
            + t["simulation"] * (residuals - 1) / max(jacobians, 1),
            "simulator_counted_s": counted,
            "counted_over_measured": counted / med["solve"],
            "algebra_s": algebra,
            "simulator_share": share,
        },
        "simulator_share": {
            "inversion": (sim_in_solve + med["start_simulation"]) / med["inversion"],
            "plan": (sim_in_solve + sim_outside) / med["wall"],
        },
    }


def run(cfg: Config) -> dict[str, Any]:
    import jax

    import flexgps
    from flexgps.physics import dynamics

    with jax.enable_x64(True):
        out: dict[str, Any] = {
            "description": __doc__.strip().splitlines()[0],
            "scenario": SCENARIO,
            "dtype": "float64",
            "overrides": dict(cfg.planner_overrides),
        }
        times = _plan_times(cfg)
        theta, t, rigid_plan = times.pop("theta"), times.pop("t"), times.pop("rigid_plan")
        out.update(times)
        try:
            out["stages"] = _stages(cfg, rigid_plan)
        except Exception as err:  # the planner's internals moved: the other figures still hold
            out["stages"] = {"error": f"{type(err).__name__}: {err}"}
        sc = flexgps.load_scenario(SCENARIO)
        population = cfg.coupled_population
        rng = np.random.default_rng(0)
        batch = theta + 1e-3 * rng.standard_normal((population,) + theta.shape)
        settle = sc.dynamics.settle

        def simulate():
            return jax.block_until_ready(dynamics.simulate(sc.arm, t, batch, settle=settle))

        t0 = time.perf_counter()
        sim = simulate()
        first = time.perf_counter() - t0
        warm = measure(simulate, repeats=cfg.repeats, min_time_s=cfg.min_time_s)
        out["generation"] = {
            "population": population,
            "steps": int(np.shape(sim.t)[-1] - 1),
            "compile_s": max(first - warm["median_s"], 0.0),
            "warm": warm,
            "per_generation_s": warm["median_s"],
            "finite": bool(np.all(np.isfinite(np.asarray(sim.w_tip)))),
        }
    return out
