"""``cpmp picture`` and the key-frame strip: PNGs drawn with matplotlib, byte-identical for the same inputs.

- ``exploration_picture``: tree.npz's vertices at their end-effector positions,
  projected onto the scene's main plane, one panel per mode, coloured by region
  (free regions light grey, touch regions in their object's colour), with the
  scene's box geoms (walls, doors at the mode's joint values, buttons), the
  interaction zones as circles, and a decoded path on top in the panels of the
  modes it passes through;
- ``partition_picture``: partition.json's tree decomposition, with graphviz's
  ``dot`` when it is installed and the tree is small enough for a layered
  drawing to stay readable, else as a radial tree drawn with matplotlib;
- ``keyframe_strip``: rendered frames in a grid, each captioned.

Every PNG carries a ``cpmp`` text chunk (JSON) listing its panels, their titles
and pixel boxes ``[left, top, right, bottom]``, so a test or a script can cut
them out, and nothing else: no software stamp or date, so the same inputs give
the same bytes.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cpmp_cli.artifacts import files
from cpmp_cli.artifacts.graph import changed_states
from cpmp_cli.artifacts.records import Partition, read_partition, read_path, require_input
from cpmp_cli.errors import InputError
from cpmp_cli.pictures import DRAWERS

DPI = 100
FREE_COLOUR = (0.80, 0.80, 0.80)
PATH_COLOUR = (0.05, 0.05, 0.05)
OBJECT_COLOURS = (  # matplotlib's tab10 without its grey
    (0.12, 0.47, 0.71), (1.00, 0.50, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16), (0.58, 0.40, 0.74),
    (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.74, 0.74, 0.13), (0.09, 0.75, 0.81),
)
EXPLORATION_FILE = "exploration.png"
DECOMPOSITION_FILE = "decomposition.png"
DOT_MAX_NODES = 40  # above this a layered drawing of a bushy tree is thousands of pixels wide


def new_figure(width_px: float, height_px: float) -> Figure:
    figure = Figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI, facecolor="white")
    FigureCanvasAgg(figure)
    return figure


def save_png(figure: Figure, target: Path, panels: list[dict], palette: bool = False) -> None:
    """Write the figure as PNG through a temporary file, with the panels in its ``cpmp`` text chunk.

    With ``palette`` the picture is reduced to 256 colours (median cut, no
    dithering): a drawing of flat colours loses nothing visible and shrinks to
    about a third.
    """
    from PIL import Image, PngImagePlugin

    canvas = figure.canvas
    canvas.draw()
    image = Image.fromarray(np.asarray(canvas.buffer_rgba())[:, :, :3])
    if palette:
        image = image.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    info = PngImagePlugin.PngInfo()
    info.add_text("cpmp", json.dumps({"panels": panels}, sort_keys=True))
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", pnginfo=info, optimize=True)
    files.write_bytes_atomic(Path(target), buffer.getvalue())


def _panel_box(figure: Figure, rect: tuple[float, float, float, float]) -> list[int]:
    """Pixel box [left, top, right, bottom] of an axes placed at ``rect`` (figure fractions, from the bottom)."""
    width, height = figure.get_size_inches() * DPI
    left, bottom, w, h = rect
    return [round(left * width), round((1 - bottom - h) * height), round((left + w) * width), round((1 - bottom) * height)]


def wrap_name(text: str, width: int, lines: int) -> str:
    """Break a long identifier after its underscores into at most ``lines`` lines of ``width`` characters."""
    words, out, line = text.replace("_", "_\x00").split("\x00"), [], ""
    for word in words:
        while len(word) > width:  # a single word longer than a line
            if line:
                out.append(line)
                line = ""
            out.append(word[:width])
            word = word[width:]
        if len(line) + len(word) > width:
            out.append(line)
            line = word
        else:
            line += word
    if line:
        out.append(line)
    if len(out) > lines:
        out = out[:lines]
        out[-1] = out[-1][: max(1, width - 3)] + "..."
    return "\n".join(out)


# --------------------------------------------------------------------------- key frames


def keyframe_strip(images: list[np.ndarray], captions: list[str], target: Path, title: str = "") -> list[dict]:
    """A grid of ``images`` (each (h, w, 3) uint8), one captioned panel each, at most 5 to a row."""
    count = len(images)
    cols = math.ceil(count / math.ceil(count / 5))
    rows = math.ceil(count / cols)
    height, width = images[0].shape[:2]
    pw = min(width, 320)
    ph = round(pw * height / width)
    gap, caption, heading = 8, 42, 26 if title else 4
    fig_w = cols * (pw + gap) + gap
    fig_h = heading + rows * (ph + caption + gap)
    figure = new_figure(fig_w, fig_h)
    if title:
        figure.text(0.5, 1 - 6 / fig_h, title, ha="center", va="top", fontsize=11)
    chars = max(12, int(pw / 6.0))  # DejaVu Sans Mono at 7 pt: 5.8 px a character
    panels = []
    for k, (image, text) in enumerate(zip(images, captions)):
        row, col = divmod(k, cols)
        left = (gap + col * (pw + gap)) / fig_w
        top = heading + row * (ph + caption + gap)
        rect = (left, 1 - (top + ph) / fig_h, pw / fig_w, ph / fig_h)
        axes = figure.add_axes(rect)
        axes.imshow(image, interpolation="antialiased")
        axes.set_axis_off()
        axes.text(0.0, -0.03, wrap_name(text, chars, 3), transform=axes.transAxes, ha="left", va="top",
                  fontsize=7, family="DejaVu Sans Mono")
        panels.append({"title": text, "box": _panel_box(figure, rect)})
    save_png(figure, target, panels)
    return panels


# --------------------------------------------------------------------------- exploration


def _scene_boxes(sim, plane) -> list[tuple[np.ndarray, tuple]]:
    """(corners (k, 2) of the projected hull, rgba) of every box geom that is not the robot's, largest first."""
    from scipy.spatial import ConvexHull, QhullError

    from cpmp_cli.pictures.view import scene_boxes

    boxes = []
    for corners, rgba in scene_boxes(sim):
        corners = corners[:, [plane.across, plane.up]]
        try:
            hull = ConvexHull(corners)
        except QhullError:  # a box seen edge-on
            continue
        boxes.append((float(hull.volume), corners[hull.vertices], rgba))
    boxes.sort(key=lambda b: -b[0])
    return [(corners, rgba) for _, corners, rgba in boxes]


def mode_title(states: tuple[str, ...], initial: tuple[str, ...], articulated: tuple[str, ...]) -> str:
    """'door1, door2 open' (objects not in their initial state, by state), or 'initial'."""
    changed: dict[str, list[str]] = {}
    for obj, state in changed_states(articulated, states, initial):
        changed.setdefault(state, []).append(obj)
    return "; ".join(f"{', '.join(objs)} {state}" for state, objs in sorted(changed.items())) or "initial"


def _region_colours(regions, objects: tuple[str, ...]) -> list[tuple[float, float, float]]:
    colours = []
    for region in regions:
        bits = [b for b in range(len(objects)) if region.mask & (1 << b)]
        if not bits:
            colours.append(FREE_COLOUR)
        else:
            colours.append(tuple(np.mean([OBJECT_COLOURS[b % len(OBJECT_COLOURS)] for b in bits], axis=0)))
    return colours


@dataclass(frozen=True)
class ExplorationInputs:
    tree: Path
    scene: Path
    kb_m: Path | None = None  # checked against the tree; its region names must be the tree's
    path: Path | None = None  # a decoded path.json to draw on top
    plane: str | None = None  # 'xy', 'yz', 'xz' (default: the zones' plane)


def exploration_picture(inputs: ExplorationInputs, target: Path) -> list[dict]:
    """Draw the exploration into ``target``; returns the panels (one per mode with vertices)."""
    from cpmp_cli.symbolic.extract import find_regions
    from cpmp_cli.artifacts.graph import read_tree
    from cpmp_cli.pictures.view import check_path, path_poses, scene_plane
    from cpmp_cli.motion.scene import Simulator, load_scene

    tree, _ = read_tree(inputs.tree)
    spec = load_scene(inputs.scene)
    if spec.joints != tree.joints or spec.object_names != tree.objects:
        raise InputError(spec.yaml_path, f"joints or objects differ from those {inputs.tree} was explored with")
    regions, region_of = find_regions(tree)
    if inputs.kb_m is not None:
        from cpmp_cli.symbolic.kb_m import load_kb_m

        kb_m = load_kb_m(inputs.kb_m)
        require_input(kb_m, "tree.npz", inputs.tree, "rerun extract")
        if sorted(kb_m.regions) != sorted(r.name for r in regions):
            raise InputError(inputs.kb_m, "its regions differ from the tree's: extract it again")
    sim = Simulator(spec)
    reach = sim.end_effectors(tree.vertices)
    plane = scene_plane(sim, inputs.plane, reach)  # a vertical plane when the workspace's heights matter
    ee = reach[:, [plane.across, plane.up]]
    route = None
    if inputs.path is not None:
        path = read_path(inputs.path)
        require_input(path, "tree.npz", inputs.tree, "rerun decode")
        check_path(path, spec)
        poses = path_poses(path, spec)
        route = (sim.end_effectors(poses.q)[:, [plane.across, plane.up]], poses)

    modes = [m for m in range(len(tree.mode_states)) if np.any(tree.modes == m)]
    scenery = {}
    for m in modes:
        sim.set_mode(tree.mode_states[m])
        zones = [(sim.zone_center(b)[[plane.across, plane.up]], sim.zone_radius(b)) for b in range(len(spec.objects))]
        scenery[m] = (_scene_boxes(sim, plane), zones)
    sim.set_mode(spec.initial_mode)

    everything = [ee] + [c for m in modes for c, _ in scenery[m][0]]
    everything += [np.array([c - r, c + r]) for m in modes for c, r in scenery[m][1]]
    low = np.min([e.min(axis=0) for e in everything], axis=0)
    high = np.max([e.max(axis=0) for e in everything], axis=0)
    margin = 0.04 * float(np.max(high - low))
    low, high = low - margin, high + margin

    cols = min(len(modes), 4)
    rows = math.ceil(len(modes) / cols)
    pw = 330 if len(modes) > 1 else 560
    ph = round(pw * (high[1] - low[1]) / (high[0] - low[0]))
    top, title_h, gap, side = 30, 18, 14, 36
    fig_w = side + cols * (pw + gap)
    entries = len(spec.objects) + 2 + (route is not None)
    legend_cols = max(1, min(entries, fig_w // 150))
    legend_h = 36 + 13 * math.ceil(entries / legend_cols)
    fig_h = top + rows * (ph + title_h + gap) + legend_h
    figure = new_figure(fig_w, fig_h)
    figure.text(0.5, 1 - 8 / fig_h, f"{spec.name}: {len(tree.vertices)} graph vertices in {len(modes)} mode(s), "
                f"{len(regions)} regions, end-effector on the {plane.name} plane",
                ha="center", va="top", fontsize=10)
    colours = np.array(_region_colours(regions, tree.objects))
    vertex_colours = colours[region_of]
    free = np.array([r.mask == 0 for r in regions])[region_of]
    panels = []
    for k, m in enumerate(modes):
        row, col = divmod(k, cols)
        rect = ((side + col * (pw + gap)) / fig_w, 1 - (top + title_h + row * (ph + title_h + gap) + ph) / fig_h,
                pw / fig_w, ph / fig_h)
        axes = figure.add_axes(rect)
        title = mode_title(tree.mode_states[m], tree.initial_mode, tree.articulated)
        count = int(np.sum(tree.modes == m))
        axes.set_title(f"{title} ({count} states)", fontsize=8, pad=3)
        boxes, zones = scenery[m]
        for corners, rgba in boxes:
            # pale, so that the vertices over them stand out
            axes.fill(corners[:, 0], corners[:, 1], facecolor=tuple(0.55 + 0.45 * c for c in rgba[:3]), linewidth=0.5,
                      zorder=1, edgecolor=tuple(0.6 * c for c in rgba[:3]))
        here = tree.modes == m
        for mask, size, z in ((here & free, 1.0, 2), (here & ~free, 2.0, 3)):
            axes.scatter(ee[mask, 0], ee[mask, 1], s=size, c=vertex_colours[mask], linewidths=0, zorder=z)
        for bit, (centre, radius) in enumerate(zones):
            colour = OBJECT_COLOURS[bit % len(OBJECT_COLOURS)]
            axes.add_patch(_circle(centre, radius, colour))
            axes.text(centre[0], centre[1] + radius * 1.15, spec.objects[bit].name, fontsize=5.5, ha="center",
                      va="bottom", color=tuple(0.7 * c for c in colour), zorder=6)
        if route is not None:
            _draw_route(axes, route, m)
        axes.set_xlim(low[0], high[0])
        axes.set_ylim(low[1], high[1])
        if plane.across_sign < 0:
            axes.invert_xaxis()
        axes.set_aspect("equal", adjustable="box")
        axes.tick_params(labelsize=6, length=2, pad=1)
        if row == rows - 1:
            axes.set_xlabel(f"{'xyz'[plane.across]} (m)", fontsize=7, labelpad=1)
        if col == 0:
            axes.set_ylabel(f"{'xyz'[plane.up]} (m)", fontsize=7, labelpad=1)
        panels.append({"title": title, "mode": m, "states": count, "box": _panel_box(figure, rect)})
    _legend(figure, spec.object_names, route is not None, legend_cols)
    save_png(figure, target, panels, palette=True)
    return panels


def _circle(centre: np.ndarray, radius: float, colour):
    from matplotlib.patches import Circle

    return Circle((float(centre[0]), float(centre[1])), radius, fill=False, linestyle="--", linewidth=0.8,
                  edgecolor=colour, zorder=5)


def _draw_route(axes, route, mode: int) -> None:
    """The decoded path's end-effector trace where it is in ``mode``; numbered dots at the steps' ends."""
    points, poses = route
    inside = poses.mode == mode
    if not np.any(inside):
        return
    trace = points.copy()
    trace[~inside] = np.nan
    axes.plot(trace[:, 0], trace[:, 1], color=PATH_COLOUR, linewidth=1.0, zorder=7)
    if inside[0]:
        axes.plot(points[0, 0], points[0, 1], marker="^", color=PATH_COLOUR, markersize=4, zorder=8)
    for number, end in enumerate(poses.step_ends, start=1):
        if inside[end]:
            axes.plot(points[end, 0], points[end, 1], marker="o", color="white", markeredgecolor=PATH_COLOUR,
                      markersize=3.5, markeredgewidth=0.7, zorder=8)
            axes.annotate(str(number), (points[end, 0], points[end, 1]), xytext=(2.5, 2.5),
                          textcoords="offset points", fontsize=5.5, zorder=9)


def _legend(figure: Figure, objects: tuple[str, ...], with_route: bool, columns: int) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], marker="o", linestyle="", color=FREE_COLOUR, markersize=5, label="free regions")]
    handles += [
        Line2D([], [], marker="o", linestyle="", color=OBJECT_COLOURS[b % len(OBJECT_COLOURS)], markersize=5,
               label=f"touching({name})")
        for b, name in enumerate(objects)
    ]
    handles.append(Line2D([], [], linestyle="--", color="grey", linewidth=0.8, label="interaction zone"))
    if with_route:
        handles.append(Line2D([], [], color=PATH_COLOUR, linewidth=1.0, marker="o", markersize=3,
                              markerfacecolor="white", label="decoded path, step ends"))
    figure.legend(handles=handles, loc="lower center", ncol=columns, fontsize=7, frameon=False,
                  bbox_to_anchor=(0.5, 0.0), borderaxespad=0.3)


# --------------------------------------------------------------------------- the decomposition


def kamada_kawai_layout(tree: Partition) -> dict[str, tuple[float, float]]:
    """Node positions by networkx's Kamada-Kawai layout (deterministic: it starts from a circle)."""
    import networkx as nx

    graph = nx.Graph()
    graph.add_nodes_from(n.id for n in tree.nodes)
    graph.add_edges_from(tree.edges)
    return {k: (float(x), float(y)) for k, (x, y) in nx.kamada_kawai_layout(graph).items()}


def _draw_partition_matplotlib(tree: Partition, target: Path) -> list[dict]:
    where = kamada_kawai_layout(tree)
    places = sorted({n.place or "" for n in tree.nodes})
    colour_of = {p: (FREE_COLOUR if not p else OBJECT_COLOURS[i % len(OBJECT_COLOURS)]) for i, p in enumerate(places)}
    size = 760
    figure = new_figure(size, size + 70)
    rect = (0.02, 70 / (size + 70), 0.96, size / (size + 70) - 0.06)
    axes = figure.add_axes(rect)
    axes.set_axis_off()
    for parent, child in tree.edges:
        shared = len(tree.shared(parent, child))
        (x0, y0), (x1, y1) = where[parent], where[child]
        axes.plot([x0, x1], [y0, y1], color=(0.55, 0.55, 0.55), linewidth=0.4 + 0.25 * shared, zorder=1)
    kids = tree.children()
    for node in tree.nodes:
        x, y = where[node.id]
        bag = len(node.propositions)
        root = node is tree.nodes[0]
        axes.scatter([x], [y], s=8 + 9 * bag, color=colour_of[node.place or ""], edgecolors="black",
                     linewidths=1.2 if root else 0.3, marker="s" if root else "o", zorder=2)
        if kids[node.id] or len(tree.nodes) <= 30:
            axes.annotate(f"{node.id}{' (root)' if root else ''}: {bag}p {len(node.actions)}a", (x, y), xytext=(3, 3),
                          textcoords="offset points", fontsize=6, zorder=3)
    xy = np.array(list(where.values()))
    low, high = xy.min(axis=0), xy.max(axis=0)
    pad = 0.06 * float(np.max(high - low)) + 1e-6
    axes.set_xlim(low[0] - pad, high[0] + pad)
    axes.set_ylim(low[1] - pad, high[1] + pad)
    axes.set_aspect("equal")
    actions = sum(len(n.actions) for n in tree.nodes)
    figure.text(0.5, 1 - 8 / (size + 70), f"{tree.heuristic}: {len(tree.nodes)} nodes, width {tree.width}, "
                f"{actions} actions assigned", ha="center", va="top", fontsize=10)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], marker="o", linestyle="", color=colour_of[p], markeredgecolor="black",
                      markeredgewidth=0.3, markersize=6, label=p or "no place") for p in places]
    figure.legend(handles=handles, loc="lower center", ncol=min(len(handles), 6), fontsize=7, frameon=False,
                  title="place of the node (dot size: propositions in its bag; 'n3: 5p 2a': 5 propositions, 2 actions; "
                  "line width: propositions shared)", title_fontsize=7)
    panels = [{"title": "decomposition", "nodes": len(tree.nodes), "box": _panel_box(figure, rect)}]
    save_png(figure, target, panels, palette=True)
    return panels


def _dot_text(tree: Partition) -> str:
    from cpmp_cli.planning.partition import partition_dot

    return partition_dot(tree)


def partition_picture(path: Path, target: Path, drawer: str = "auto") -> str:
    """Draw partition.json into ``target``; returns how ('graphviz dot' or 'matplotlib (reason)')."""
    from cpmp_cli.planning.partition import draw_dot_png

    tree = read_partition(path).partition
    if drawer not in DRAWERS:
        raise ValueError(f"unknown drawer {drawer!r}")
    reason = ""
    if drawer == "dot" or (drawer == "auto" and len(tree.nodes) <= DOT_MAX_NODES):
        reason = draw_dot_png(_dot_text(tree), target)
        if not reason:
            return "graphviz dot"
        if drawer == "dot":
            from cpmp_cli.errors import ToolFailedError

            raise ToolFailedError(f"{path}: no picture with dot: {reason}")
    elif drawer == "auto":
        reason = f"{len(tree.nodes)} nodes: a layered drawing would be too wide"
    _draw_partition_matplotlib(tree, target)
    return "matplotlib" + (f" ({reason})" if reason else "")
