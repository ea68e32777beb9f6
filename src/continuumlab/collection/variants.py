"""A design-of-experiments sweep over robot variants: one dataset per variant, one summary.

``continuumlab collect --vary segments=2,3,4 --vary tendon_radius_mm=30,38.2``
collects the same targets on every combination of the given design parameters
(here 3 × 2 = 6 robots), one after the other, each one's chunks spread over the
backend (local processes or the Dask cluster of :func:`continuumlab.parallel.backend`).
The folder it writes is a *variant set*::

    OUT/variants.json          the manifest: base design, the --vary axes, and per
                               variant its name, parameters, dataset file, robot
                               (schema: collection.variant_files.VariantManifest)
    OUT/<slug>.parquet         one dataset per variant (slug: segments-2_tendon_radius_mm-30)
    OUT/summary.csv            per variant: reach, baseline error, noise floor
                               (schema: collection.variant_files.VariantSummary)

``benchmark`` and ``validate`` accept the folder (or its manifest) and run once
per variant (:func:`load_variant_set`).

Summary columns
    ``reachable_share`` (fraction of targets reached), ``reach_deg`` (largest
    bend reached, deg, over usable rows), ``baseline_rmse_mm`` (RMS of the
    recorded lengths minus the paper's decoupled transfer function of the
    measured angles, mm, usable rows: how far the paper's law is from this
    robot), ``noise_floor_mse_mm2`` (mean MSE of the repeats about their target
    means, mm²: the best any model can score), ``settles_per_target`` and
    ``seconds`` (collection cost).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from continuumlab.collection.checkpoint import remove_checkpoint
from continuumlab.collection.collect import collect
from continuumlab.collection.designs import TargetDesign
from continuumlab.collection.inverse import BASELINE
from continuumlab.collection.noise import Noise
from continuumlab.collection.variant_files import VariantManifest, VariantSummary
from continuumlab.data.dataset import Dataset
from continuumlab.errors import DatasetError, DesignError
from continuumlab.io import (
    JSONDocumentError,
    check_output_folder,
    json_default,
    jsonable,
    load_json_text,
)
from continuumlab.results import read_result_text
from continuumlab.robot.design import RobotDesign

__all__ = [
    "MANIFEST",
    "SUMMARY",
    "Variant",
    "collect_variants",
    "load_variant_set",
    "parse_vary",
    "variant_summary",
]

#: File names inside a variant set's folder.
MANIFEST = "variants.json"
SUMMARY = "summary.csv"


@dataclass(frozen=True)
class Variant:
    """One robot of the sweep: the base design with some parameters changed.

    Attributes
    ----------
    changes : tuple of (str, value)
        Parameter name and value, in the order of the ``--vary`` options.
    design : RobotDesign
        The resulting (validated) design.
    """

    changes: tuple[tuple[str, Any], ...]
    design: RobotDesign

    @property
    def name(self) -> str:
        """'segments=2, tendon_radius_mm=30' (the base design: 'base')."""
        return ", ".join(f"{k}={v}" for k, v in self.changes) or "base"

    @property
    def slug(self) -> str:
        """A file-safe name: 'segments-2_tendon_radius_mm-30'."""
        text = "_".join(f"{k}-{v}" for k, v in self.changes) or "base"
        return re.sub(r"[^A-Za-z0-9_.-]", "-", text)


def parse_vary(specs: Sequence[str], base: RobotDesign) -> list[Variant]:
    """The variants of ``--vary NAME=V1,V2,...`` options: every combination, in order.

    Parameters
    ----------
    specs : sequence of str
        ``"segments=2,3,4"``, ``"tendon_radius_mm=30,38.2"``: a parameter of
        :class:`~continuumlab.robot.design.RobotDesign` and its values (ints,
        numbers, true/false, none, or words for ``mounting``).
    base : RobotDesign
        The design every variant starts from.

    Returns
    -------
    list of Variant
        The Cartesian product, the first option varying slowest.

    Raises
    ------
    DesignError
        A malformed option, an unknown or repeated parameter, a value of the
        wrong type, or a combination the design rejects (the message names it).

    Examples
    --------
    >>> vs = parse_vary(["segments=2,3", "tendon_radius_mm=30,38.2"], RobotDesign())
    >>> [v.name for v in vs][:2], len(vs)
    (['segments=2, tendon_radius_mm=30.0', 'segments=2, tendon_radius_mm=38.2'], 4)
    """
    known = {f.name: f for f in dataclasses.fields(RobotDesign)}
    axes: list[tuple[str, list[Any]]] = []
    for spec in specs:
        name, sep, values = str(spec).partition("=")
        name = name.strip()
        if not sep or not name or not values.strip():
            raise DesignError(f"--vary {spec!r}: write NAME=V1,V2,... e.g. segments=2,3,4")
        if name not in known:
            raise DesignError(
                f"--vary {spec!r}: {name!r} is not a design parameter; one of {', '.join(known)}"
            )
        if name in (a for a, _ in axes):
            raise DesignError(f"--vary {spec!r}: {name} is varied twice; list its values once")
        default = getattr(base, name)
        parsed = [_parse_value(name, v.strip(), default, spec) for v in values.split(",")]
        if len(set(map(repr, parsed))) != len(parsed):
            raise DesignError(f"--vary {spec!r}: a value is listed twice")
        axes.append((name, parsed))
    out = []
    for combo in itertools.product(*(vals for _, vals in axes)):
        changes = tuple(zip((a for a, _ in axes), combo, strict=True))
        try:
            design = base.replace(**dict(changes))
        except DesignError as exc:
            raise DesignError(
                f"variant {', '.join(f'{k}={v}' for k, v in changes)}: {exc}"
            ) from None
        out.append(Variant(changes, design))
    return out


def _parse_value(name: str, text: str, default: Any, spec: str) -> Any:
    """One value of a ``--vary`` list, typed like the parameter's default."""
    low = text.lower()
    if name == "bend_limit_deg" and low in ("none", "off"):
        return None
    if isinstance(default, bool):
        if low in ("true", "yes", "1", "on"):
            return True
        if low in ("false", "no", "0", "off"):
            return False
        raise DesignError(f"--vary {spec!r}: {name} takes true or false, got {text!r}")
    if isinstance(default, str):
        return text
    try:
        number = float(text)
    except ValueError:
        raise DesignError(f"--vary {spec!r}: {name} takes numbers, got {text!r}") from None
    if isinstance(default, int):
        if not number.is_integer():
            raise DesignError(f"--vary {spec!r}: {name} takes whole numbers, got {text!r}")
        return int(number)
    return number


def _routed_design(ds: Dataset) -> RobotDesign | None:
    """The dataset's design when it has a routing other than the paper's (else None)."""
    raw = ds.meta.get("design")
    if not isinstance(raw, dict) or "tendons" not in raw:
        return None
    design = RobotDesign.from_dict(raw)
    return None if design.default_routing and design.drive.identity else design


def _tendons_of(ds: Dataset) -> int:
    design = _routed_design(ds)
    return 3 if design is None else design.n_tendons


def _baseline_of(ds: Dataset) -> Any:
    """The baseline law of the dataset's robot: the paper's, or its routing's (commands)."""
    from continuumlab.controllers.decoupled import RoutingBaseline

    design = _routed_design(ds)
    if design is None:
        return lambda X: X @ BASELINE.T
    return RoutingBaseline(design)


def variant_summary(ds: Dataset) -> dict[str, Any]:
    """Reach, the paper's baseline error and the noise floor of one variant's dataset."""
    s = ds.summary()
    good = ds.usable()
    X, Y = good.X, good.Y
    baseline = (
        float(np.sqrt(np.mean((Y - _baseline_of(ds)(X)) ** 2)))
        if len(good) and X.shape[1] == 2 and Y.shape[1] == _tendons_of(ds)
        else float("nan")
    )
    floor = s["noise_floor"]
    return {
        "rows": s["rows"],
        "targets": s["targets"],
        "reachable_share": s["reachable_share"],
        "reach_deg": float(np.hypot(X[:, 0], X[:, 1]).max()) if len(good) else float("nan"),
        "baseline_rmse_mm": baseline,
        "noise_floor_mse_mm2": float(floor["mean_mse"]) if floor else float("nan"),
        "settles_per_target": float(ds.meta.get("solver", {}).get("settles_per_target", np.nan)),
    }


def collect_variants(
    variants: Sequence[Variant],
    design: TargetDesign,
    out_dir: str | os.PathLike[str],
    *,
    repeats: int = 5,
    noise: Noise | None = None,
    seed: int = 0,
    workers: int = 1,
    client: Any = None,
    progress: bool = True,
    simulator: Callable[[RobotDesign], Any] | None = None,
    on_variant: Callable[[Variant, Dataset], None] | None = None,
) -> pd.DataFrame:
    """Collect ``design`` on every variant; write the variant set; return its summary.

    Each variant is collected with :func:`~continuumlab.collection.collect.collect`
    (same targets, repeats, noise and seed), its finished chunks kept in
    ``OUT/<slug>.parquet.partial/`` until its dataset is written: an interrupted
    sweep, started again, skips the variants already written (their files are
    checked against the manifest) and resumes the one it stopped in.

    Parameters
    ----------
    variants : sequence of Variant
        From :func:`parse_vary`.
    design : TargetDesign
        The targets (deg), the same for every variant.
    out_dir : path-like
        The folder of the variant set (created).
    repeats, noise, seed, workers, client, progress
        As for :func:`~continuumlab.collection.collect.collect`.
    simulator : callable, optional
        RobotDesign -> simulator (default :class:`~continuumlab.robot.simulator.Simulator`).
    on_variant : callable, optional
        Called with each variant and its dataset once it is written.

    Returns
    -------
    DataFrame
        One row per variant: ``variant``, ``file``, its parameters, then the
        :func:`variant_summary` columns and ``seconds``.
    """
    if not variants:
        raise DesignError("no variants to collect")
    out = check_output_folder(out_dir, create=True)
    noise = noise if noise is not None else Noise()
    if simulator is None:
        from continuumlab.robot.simulator import Simulator

        simulator = Simulator
    manifest: dict[str, Any] = {
        "axes": _axes(variants),
        "doe": design.to_dict(),
        "repeats": int(repeats),
        "noise": noise.to_dict(),
        "seed": int(seed),
        "variants": [],
    }
    old = _read_manifest(out / MANIFEST) if (out / MANIFEST).is_file() else None
    rows = []
    for v in variants:
        file = f"{v.slug}.parquet"
        path = out / file
        entry: dict[str, Any] = {
            "name": v.name,
            "slug": v.slug,
            "changes": dict(v.changes),
            "file": file,
            "design": v.design.to_dict(),
        }
        start = time.perf_counter()
        if path.is_file() and _same_run(old, manifest, entry):
            ds = Dataset.load(path)
            seconds = float(_old_entry(old, v.slug).get("seconds", np.nan))
        else:
            checkpoint = out / f"{file}.partial"
            ds = collect(
                simulator(v.design),
                design,
                repeats=repeats,
                noise=noise,
                seed=seed,
                workers=workers,
                client=client,
                checkpoint=checkpoint,
                progress=progress,
            )
            ds.save(path)
            remove_checkpoint(checkpoint)
            seconds = time.perf_counter() - start
        entry["seconds"] = seconds
        manifest["variants"].append(entry)
        # the manifest after every variant: an interrupted sweep keeps what it finished
        _write_manifest(out / MANIFEST, {**manifest, "complete": False})
        if on_variant is not None:
            on_variant(v, ds)
        rows.append(
            {"variant": v.name, "file": file, **dict(v.changes), **variant_summary(ds)}
            | {"seconds": seconds}
        )
    _write_manifest(out / MANIFEST, {**manifest, "complete": True})
    table = pd.DataFrame(rows)
    VariantSummary(table, where=str(out / SUMMARY)).save(out / SUMMARY)
    return table


def load_variant_set(path: str | os.PathLike[str]) -> list[tuple[str, str, Path, RobotDesign]]:
    """The variants of a set written by :func:`collect_variants`: a folder or its manifest.

    Returns
    -------
    list of (name, slug, dataset path, RobotDesign)

    Raises
    ------
    DatasetError
        No manifest, an unfinished sweep, or a dataset file that is missing.
    """
    p = Path(path)
    manifest = p / MANIFEST if p.is_dir() else p
    if not manifest.is_file():
        raise DatasetError(
            f"{p}: not a variant set (no {MANIFEST}); write one with 'continuumlab collect --vary'"
        )
    raw = VariantManifest.check_version(_parse_manifest(manifest), where=str(manifest))
    if raw.get("complete", False) is not True:
        raise DatasetError(
            f"{manifest}: the sweep did not finish; run the same 'collect --vary' again "
            "to complete it"
        )
    doc = VariantManifest.from_document(raw, where=str(manifest))
    out = []
    for v in doc.variants:
        file = manifest.parent / v.file
        if not file.is_file():
            raise DatasetError(f"{manifest}: variant {v.name!r}: {file} is missing")
        out.append((v.name, v.slug, file, RobotDesign.from_dict(v.design)))
    if not out:
        raise DatasetError(f"{manifest}: no variants listed")
    return out


def is_variant_set(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a variant set's folder or manifest."""
    p = Path(path)
    return (p / MANIFEST).is_file() if p.is_dir() else p.name == MANIFEST and p.is_file()


def _axes(variants: Sequence[Variant]) -> dict[str, list[Any]]:
    axes: dict[str, list[Any]] = {}
    for v in variants:
        for k, val in v.changes:
            if val not in axes.setdefault(k, []):
                axes[k].append(val)
    return axes


def _parse_manifest(path: Path) -> object:
    """The parsed JSON of a manifest (through :func:`continuumlab.io.load_json_text`)."""
    text = read_result_text(path, DatasetError)
    try:
        return load_json_text(text)
    except JSONDocumentError as exc:
        raise DatasetError(f"{path}: {exc}; not a variant manifest") from None


def _read_manifest(path: Path) -> dict[str, Any]:
    """A manifest as plain data, checked against :class:`VariantManifest` (any version
    but this one's, a wrong type or an unknown key is a DatasetError)."""
    doc = VariantManifest.from_document(_parse_manifest(path), where=str(path))
    return doc.model_dump(mode="python")


def _old_entry(old: dict[str, Any] | None, slug: str) -> dict[str, Any]:
    for e in (old or {}).get("variants", []):
        if e.get("slug") == slug:
            return dict(e)
    return {}


def _same_run(old: dict[str, Any] | None, new: dict[str, Any], entry: dict[str, Any]) -> bool:
    """Whether a written variant dataset came from the same collection (reuse it)."""
    if old is None:
        return False
    same = all(
        json.dumps(old.get(k), sort_keys=True, default=json_default)
        == json.dumps(new[k], sort_keys=True, default=json_default)
        for k in ("doe", "repeats", "noise", "seed")
    )
    prev = _old_entry(old, entry["slug"])
    return same and prev.get("design") == entry["design"]


def _write_manifest(path: Path, doc: dict[str, Any]) -> None:
    VariantManifest.model_validate(jsonable(doc)).save(path)
