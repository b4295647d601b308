"""A sweep folder's ``manifest.json``: what the sweep is, written before its first row.

The manifest is separate from ``sweep.json`` (the summary written at the end, with timings):
it is written once when the sweep starts, atomically, and changed only when a resume grows the
member grid, so a resume can always tell whose rows ``sweep.csv`` holds. Its ``hash`` is the
sha256 of the canonical JSON of :func:`identity`: everything that changes a row (the scenario,
its planner and GA options, the float precision) and nothing that does not (timings, the chunk,
the description, the scenario's own C1, which the grid replaces).

A resume must match the hash. The grid may grow: members of a new grid are added (the manifest
lists every grid the folder has run), rows of earlier grids are kept. A sweep over a scenario grid
(``arm.EI``, …) records the grid's fields in its identity (their values leave it, as C1's does)
and each grid's values under ``"params"``; a sweep without one has exactly the manifest, hash and
columns it had before grids existed, so older folders resume unchanged.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
from pathlib import Path
from typing import Any

import jax
import numpy as np

from flexgps.io.files import to_jsonable, write_json
from flexgps.io.results import environment
from flexgps.io.sweep_csv import columns
from flexgps.planning._sweep import c1_key

MANIFEST = "manifest.json"
FORMAT = "flexgps-sweep/1"


def identity(scenario, grid_fields=()) -> dict[str, Any]:
    """The canonical description of what a sweep's rows depend on (JSON types only).

    ``grid_fields`` (dotted scenario fields swept over) are listed, and their values dropped.
    """
    doc = to_jsonable(scenario)
    doc.pop("description", None)
    doc.pop("c1", None)
    for field in grid_fields:
        *parents, leaf = field.split(".")
        node = doc
        for name in parents:
            node = node[name]
        node.pop(leaf, None)
    ident = {"scenario": doc, "x64": bool(jax.config.jax_enable_x64)}
    if grid_fields:
        ident["grid_fields"] = list(grid_fields)
    return ident


def sweep_hash(ident: dict[str, Any]) -> str:
    """sha256 (hex) of ``ident`` as canonical JSON (sorted keys, no spaces, ASCII)."""
    text = json.dumps(ident, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def grid(c1, seeds, params=None) -> dict[str, Any]:
    """One grid of the manifest: C1 values, seeds and (a scenario grid) ``{field: values}``."""
    out: dict[str, Any] = {
        "c1": [float(v) for v in np.asarray(c1)],
        "seeds": [int(s) for s in seeds],
    }
    if params:
        out["params"] = {k: [float(v) for v in np.asarray(vs)] for k, vs in params.items()}
    return out


def grid_fields(manifest: dict) -> tuple[str, ...]:
    """The scenario fields a folder's sweep runs over (``()`` without a scenario grid)."""
    return tuple(manifest.get("identity", {}).get("grid_fields", ()))


def new_manifest(scenario, c1, seeds, params=None) -> dict[str, Any]:
    """The manifest of a sweep of ``scenario`` over ``c1 × seeds`` (× the ``params`` grid)."""
    ident = identity(scenario, tuple(params or ()))
    return {
        "format": FORMAT,
        "scenario": scenario.name,
        "hash": sweep_hash(ident),
        "identity": ident,
        "grids": [grid(c1, seeds, params)],
        "columns": list(columns(tuple(params or ()))),
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "environment": environment(),
    }


def read_manifest(folder: str | os.PathLike) -> dict[str, Any] | None:
    """The folder's manifest, None if it has none; ValueError if it is not one."""
    path = Path(folder) / MANIFEST
    if not path.exists():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        if doc.get("format") != FORMAT or not isinstance(doc.get("hash"), str):
            raise ValueError(f"format {doc.get('format')!r}, expected {FORMAT!r}")
        doc["grids"] = [grid(g["c1"], g["seeds"], g.get("params")) for g in doc["grids"]]
    except (ValueError, KeyError, TypeError, AttributeError) as err:
        raise ValueError(
            f"{path} is not a flexgps sweep manifest ({str(err).splitlines()[0]}); "
            "choose another --out"
        ) from None
    return doc


def _flat(doc, prefix: str = "") -> dict[str, Any]:
    if isinstance(doc, dict):
        out: dict[str, Any] = {}
        for k, v in doc.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: doc}


def differences(old: dict, new: dict, limit: int = 3) -> str:
    """The first ``limit`` fields where two identities differ, as one phrase."""
    a, b = _flat(old), _flat(new)
    keys = [k for k in {**a, **b} if a.get(k, "—") != b.get(k, "—")]
    shown = [
        f"{k.removeprefix('scenario.')} {a.get(k, '—')!r} there, {b.get(k, '—')!r} here"
        for k in keys[:limit]
    ]
    more = f", and {len(keys) - limit} more" if len(keys) > limit else ""
    return "; ".join(shown) + more


def check_same(folder: str | os.PathLike, manifest: dict, scenario, params=None) -> None:
    """ValueError (one line, naming what differs) unless ``manifest`` is a sweep of ``scenario``
    (over the scenario grid ``params``, ``{field: values}``)."""
    ident = identity(scenario, tuple(params or ()))
    if manifest["hash"] == sweep_hash(ident):
        return
    diff = differences(manifest.get("identity", {}), ident) or "hash only"
    raise ValueError(
        f"{folder} holds a sweep of {manifest.get('scenario')} ({manifest['hash'][:12]}), not "
        f"{scenario.name} ({sweep_hash(ident)[:12]}): {diff}; choose another --out"
    )


def _axes(g: dict, fields) -> list[set]:
    """A grid's axes as sets of keys: C1, seeds, then each scenario field's values."""
    params = g.get("params", {})
    return [
        {c1_key(v) for v in g["c1"]},
        set(g["seeds"]),
        *({c1_key(v) for v in params.get(f, ())} for f in fields),
    ]


def covers(manifest: dict, c1, seeds, params=None) -> bool:
    """Whether one of the manifest's grids holds every member of ``c1 × seeds`` (× ``params``)."""
    fields = grid_fields(manifest)
    want = _axes(grid(c1, seeds, params), fields)
    return any(
        all(w <= a for w, a in zip(want, _axes(g, fields), strict=True)) for g in manifest["grids"]
    )


def accepts(manifest: dict):
    """``accept(c1, seed, *values)``: whether a member belongs to one of the manifest's grids."""
    fields = grid_fields(manifest)
    grids = [_axes(g, fields) for g in manifest["grids"]]

    def accept(c1: float, seed: int, *values: float) -> bool:
        key = (c1_key(c1), seed, *(c1_key(v) for v in values))
        return len(key) == 2 + len(fields) and any(
            all(k in axis for k, axis in zip(key, axes, strict=True)) for axes in grids
        )

    return accept


def open_sweep(
    folder: str | os.PathLike, scenario, c1, seeds, *, resume: bool, params=None
) -> dict:
    """The folder's manifest for a sweep of ``scenario`` over ``c1 × seeds`` (× the scenario
    grid ``params``, ``{field: values}``), written if new.

    Refuses (ValueError, one line) a folder that holds a sweep without ``resume``, a sweep.csv
    without a manifest, or a manifest of another sweep. A resume with a grid the folder has not
    run adds that grid to the manifest. The caller holds the folder's lock.
    """
    folder = Path(folder)
    manifest = read_manifest(folder)
    csv_path = folder / "sweep.csv"
    if not resume and (manifest is not None or csv_path.exists()):
        held = csv_path if csv_path.exists() else folder / MANIFEST
        raise ValueError(f"{held} exists: pass --resume to complete it, or choose another --out")
    if manifest is None:
        if csv_path.exists():
            raise ValueError(
                f"{csv_path} has no {MANIFEST} (written by an older flexgps or another program), "
                "so it cannot be checked against this sweep; choose another --out"
            )
        manifest = new_manifest(scenario, c1, seeds, params)
        write_json(folder / MANIFEST, manifest)
        return manifest
    check_same(folder, manifest, scenario, params)
    if not covers(manifest, c1, seeds, params):
        manifest["grids"].append(grid(c1, seeds, params))
        write_json(folder / MANIFEST, manifest)
    return manifest


def version_note(manifest: dict) -> str | None:
    """A line when the sweep was started with other flexgps/JAX versions (rows may differ)."""
    then, now = manifest.get("environment", {}), environment()
    changed = [f"{k} {then.get(k)} → {now[k]}" for k in ("flexgps", "jax") if then.get(k) != now[k]]
    if not changed:
        return None
    return (
        f"this sweep was started with other versions ({', '.join(changed)}); "
        "its new rows may differ from the old ones in the last digits"
    )


__all__ = [
    "FORMAT",
    "MANIFEST",
    "accepts",
    "check_same",
    "covers",
    "differences",
    "grid",
    "grid_fields",
    "identity",
    "new_manifest",
    "open_sweep",
    "read_manifest",
    "sweep_hash",
    "version_note",
]
