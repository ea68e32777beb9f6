"""Rotatable 3D plots for the report: the learned surfaces and the robot's shapes.

Each function returns a Plotly figure as JSON (``data`` and ``layout``); the
page draws it with the plotly.js bundled in the ``plotly`` package, embedded
inline, so the page needs no network: gzip-compressed and base64-encoded
(:func:`plotly_js_packed`, a third of the text's size; the page inflates it with
the browser's own ``DecompressionStream``), or as plain text (:func:`plotly_js`).
:func:`compact_figure_json` stores a figure's float arrays as float32.
"""

from __future__ import annotations

import base64
import functools
import gzip
import json
from typing import Any

import numpy as np
from numpy.typing import NDArray

from continuumlab.report.figures.style import tendon_color

#: Colour of each tendon's surface and points (the figures' L1..L3 colours).
_SCALES = {"L1": "Greens", "L2": "Oranges", "L3": "Purples"}
_COLORS = {"L1": "#1b9e77", "L2": "#d95f02", "L3": "#7570b3"}


def plotly_js() -> str:
    """The plotly.js bundle (minified) shipped with the ``plotly`` package."""
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


@functools.lru_cache(maxsize=1)
def plotly_js_packed() -> str:
    """The plotly.js bundle gzip-compressed (level 9, no timestamp) and base64-encoded.

    About 1.96 MB of text for the 4.8 MB bundle of plotly 7; the same bytes every
    call (no time in the gzip header), computed once per process (about a second).
    Base64 has no ``<``, so the text is safe inside any ``<script>`` element.
    """
    packed = gzip.compress(plotly_js().encode("utf-8"), compresslevel=9, mtime=0)
    return base64.b64encode(packed).decode("ascii")


def _float32_arrays(node: Any) -> Any:
    """``node`` with every plotly typed array of float64 (``{"dtype": "f8", "bdata"}``)
    stored as float32 instead; everything else as it was."""
    if isinstance(node, list):
        return [_float32_arrays(v) for v in node]
    if not isinstance(node, dict):
        return node
    if node.get("dtype") == "f8" and isinstance(node.get("bdata"), str):
        values = np.frombuffer(base64.b64decode(node["bdata"]), dtype="<f8")
        packed = {
            "dtype": "f4",
            "bdata": base64.b64encode(values.astype("<f4").tobytes()).decode("ascii"),
        }
        if "shape" in node:
            packed["shape"] = node["shape"]
        return packed
    return {k: _float32_arrays(v) for k, v in node.items()}


def compact_figure_json(text: str) -> str:
    """A Plotly figure's JSON (as ``fig.to_json()`` writes it) in fewer bytes, same figure.

    Float arrays become float32: 7 significant digits, against the 2 or 3 that the
    figures' hover labels show (``%{z:.2f}`` mm on lengths under 100 mm) and the
    sub-pixel steps of a plot 1,000 pixels wide; NaN (the gaps between the robot's
    disk outlines) stays NaN. Written with no spaces and raw UTF-8 (plotly writes
    ``/`` as ``\\u002f``, a sixth of a base64 array's characters made six times
    longer). The text still needs :func:`continuumlab.report.html.json_script`.

    Examples
    --------
    >>> import numpy as np, plotly.graph_objects as go
    >>> fig = go.Figure(go.Scatter(x=np.array([0.1, np.nan]), name="α"))
    >>> compact = json.loads(compact_figure_json(fig.to_json()))["data"][0]
    >>> compact["x"]["dtype"], compact["name"]
    ('f4', 'α')
    """
    doc = _float32_arrays(json.loads(text))
    return json.dumps(doc, ensure_ascii=False, separators=(",", ":"), allow_nan=False)


def surfaces_figure(
    surfaces: dict[str, Any],
    outputs: tuple[str, ...],
    measured: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    best: str | None = None,
) -> str:
    """Each model's predicted tendon length over (yaw, pitch), one model and tendon at a time.

    Parameters
    ----------
    surfaces : dict
        From :func:`continuumlab.report.surfaces.model_surfaces`.
    outputs : tuple of str
        Output names, e.g. ``("L1", "L2", "L3")``.
    measured : (X, Y), optional
        Measured inputs (n, 2) in degrees and outputs (n, m) in mm, drawn as points.
    best : str, optional
        The model shown first.

    Returns
    -------
    str
        A Plotly figure as JSON: one surface trace per model and output (one visible),
        one point cloud per output, and a menu to choose.
    """
    import plotly.graph_objects as go

    names = list(surfaces["models"])
    if best in names:
        names.remove(best)
        names.insert(0, best)
    fig = go.Figure()
    pairs = [(m, j) for m in names for j in range(len(outputs))]
    for m, j in pairs:
        out = outputs[j]
        fig.add_trace(
            go.Surface(
                x=surfaces["alpha"],
                y=surfaces["beta"],
                z=np.asarray(surfaces["models"][m][j]),
                colorscale=_SCALES.get(out, "Viridis"),
                showscale=False,
                opacity=0.9,
                name=f"{m}: {out}",
                visible=(m, j) == pairs[0],
                hovertemplate="α %{x:.1f}°<br>β %{y:.1f}°<br>" + out + " %{z:.2f} mm<extra>"
                f"{m}</extra>",
            )
        )
    if measured is not None:
        X, Y = measured
        for j, out in enumerate(outputs):
            fig.add_trace(
                go.Scatter3d(
                    x=X[:, 0],
                    y=X[:, 1],
                    z=Y[:, j],
                    mode="markers",
                    marker={"size": 2, "color": _COLORS.get(out, "#333")},
                    name=f"measured {out}",
                    visible=j == 0,
                )
            )
    n_points = len(outputs) if measured is not None else 0
    buttons = []
    for k, (m, j) in enumerate(pairs):
        visible = [i == k for i in range(len(pairs))]
        visible += [i == j for i in range(n_points)]
        buttons.append(
            {"label": f"{m}: {outputs[j]}", "method": "update", "args": [{"visible": visible}]}
        )
    fig.update_layout(
        updatemenus=[{"buttons": buttons, "x": 0.0, "y": 1.12, "xanchor": "left"}],
        scene={
            "xaxis_title": "yaw α [deg]",
            "yaxis_title": "pitch β [deg]",
            "zaxis_title": "tendon length change [mm]",
        },
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
        height=560,
        legend={"x": 0.8, "y": 0.95},
    )
    return str(fig.to_json())


def shapes_figure(
    shapes: dict[int, tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.str_]]],
) -> str:
    """The robot's backbone at the end of every hold of the validation sweep, per N.

    Parameters
    ----------
    shapes : dict of int to (backbones, targets, axis)
        For each N: backbones (m, points, 3) in mm, targets (m, 2) in degrees and
        axis (m,) ``"yaw"`` or ``"pitch"``.

    Returns
    -------
    str
        A Plotly figure as JSON, with a menu choosing N; one line per hold, coloured by the
        swept target angle.
    """
    import plotly.graph_objects as go
    from plotly.colors import sample_colorscale

    fig = go.Figure()
    owners: list[int] = []
    counts = sorted(shapes)
    for n in counts:
        backbones, targets, axis = shapes[n]
        for i in range(len(backbones)):
            swept = targets[i, 0] if axis[i] == "yaw" else targets[i, 1]
            color = sample_colorscale("RdBu_r", (swept + 90) / 180)[0]
            b = backbones[i]
            fig.add_trace(
                go.Scatter3d(
                    x=b[:, 0],
                    y=b[:, 1],
                    z=b[:, 2],
                    mode="lines",
                    line={
                        "color": color,
                        "width": 4,
                        "dash": "solid" if axis[i] == "yaw" else "dot",
                    },
                    name=f"N = {n}, {axis[i]} {swept:.0f}°",
                    showlegend=False,
                    visible=n == counts[-1],
                    hovertemplate=f"N = {n}, target {axis[i]} {swept:.0f}°<extra></extra>",
                )
            )
            owners.append(n)
    buttons = [
        {
            "label": f"N = {n}",
            "method": "update",
            "args": [{"visible": [o == n for o in owners]}],
        }
        for n in counts
    ]
    fig.update_layout(
        updatemenus=[
            {"buttons": buttons, "x": 0.0, "y": 1.1, "xanchor": "left", "active": len(counts) - 1}
        ],
        scene={
            "xaxis_title": "x [mm]",
            "yaxis_title": "y [mm]",
            "zaxis_title": "z [mm]",
            "aspectmode": "data",
        },
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
        height=520,
    )
    return str(fig.to_json())


def surfaces_static(
    surfaces: dict[str, Any], outputs: tuple[str, ...], model: str, path: Any
) -> Any:
    """The static (print) image of one model's surfaces, all outputs side by side."""
    from continuumlab.report.figures.style import new_figure, save

    fig, _ = new_figure(1, 1, width=4.2 * len(outputs), height=4.2)
    fig.clf()
    A, B = np.meshgrid(surfaces["alpha"], surfaces["beta"])
    for j, out in enumerate(outputs):
        ax = fig.add_subplot(1, len(outputs), j + 1, projection="3d")
        ax.plot_surface(A, B, surfaces["models"][model][j], cmap=_SCALES.get(out, "viridis"))
        ax.set_xlabel("yaw α [deg]")
        ax.set_ylabel("pitch β [deg]")
        ax.set_zlabel(f"{out} [mm]")
        ax.set_title(f"{model}: {out}(α, β)")
    fig.suptitle(f"Learned map of the best model ({model}): tendon length change over the targets")
    return save(fig, path)


def robot_json(views: list[tuple[str, dict[str, NDArray[np.float64]]]]) -> str:
    """The robot's disks, backbone and tendons in 3D, one pose at a time (menu).

    Parameters
    ----------
    views : list of (title, geometry)
        Geometry from :func:`continuumlab.report.figures.robot.robot_geometry` (mm).

    Returns
    -------
    str
        A Plotly figure as JSON.
    """
    import plotly.graph_objects as go

    fig = go.Figure()
    per_view = 5
    for k, (_, geo) in enumerate(views):
        rings = geo["disks"]
        # every disk outline in one trace, separated by gaps
        gap = np.full((len(rings), 1, 3), np.nan)
        outline = np.concatenate([rings, rings[:, :1], gap], axis=1).reshape(-1, 3)
        traces = [
            go.Scatter3d(
                x=outline[:, 0],
                y=outline[:, 1],
                z=outline[:, 2],
                mode="lines",
                line={"color": "#576574", "width": 2},
                name="disks",
                connectgaps=False,
            ),
            go.Scatter3d(
                x=geo["backbone"][:, 0],
                y=geo["backbone"][:, 1],
                z=geo["backbone"][:, 2],
                mode="lines+markers",
                line={"color": "black", "width": 5},
                marker={"size": 2},
                name="backbone",
            ),
        ]
        for j, tendon in enumerate(geo["tendons"]):
            out = f"L{j + 1}"
            traces.append(
                go.Scatter3d(
                    x=tendon[:, 0],
                    y=tendon[:, 1],
                    z=tendon[:, 2],
                    mode="lines",
                    line={"color": _COLORS.get(out, tendon_color(out)), "width": 4},
                    name=f"tendon {j + 1}",
                )
            )
        for t in traces:
            t.visible = k == 0
            fig.add_trace(t)
    n = len(views) * per_view
    buttons = [
        {
            "label": title,
            "method": "update",
            "args": [{"visible": [k * per_view <= i < (k + 1) * per_view for i in range(n)]}],
        }
        for k, (title, _) in enumerate(views)
    ]
    # one cube around every pose: true proportions, and the whole robot in view
    pts = np.concatenate([geo["disks"].reshape(-1, 3) for _, geo in views])
    centre = (pts.max(axis=0) + pts.min(axis=0)) / 2
    half = float(np.max(np.ptp(pts, axis=0))) / 2 or 1.0
    axes = {
        f"{c}axis": {"title": f"{c} [mm]", "range": [float(m - half), float(m + half)]}
        for c, m in zip("xyz", centre, strict=True)
    }
    fig.update_layout(
        updatemenus=[{"buttons": buttons, "x": 0.0, "y": 1.1, "xanchor": "left"}],
        scene={**axes, "aspectmode": "cube", "camera": {"eye": {"x": 1.4, "y": -1.4, "z": 0.8}}},
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
        height=600,
    )
    return str(fig.to_json())
