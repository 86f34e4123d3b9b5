"""A layout's plumbing drawn as a schematic in plan view (``pneumaroll layout FILE --out``).

The network is a :mod:`networkx` graph: the four airsprings pinned at their corners (front to
the right, left side up), the tank ahead of the axles, and the rest (tees, volumes, valves)
placed by networkx's force-directed layout around them.  Hoses are drawn as edges whose width
follows the diameter, labelled with diameter and length; each valve has its supply line from the
tank and a dashed arrow to the airspring it senses.
"""
from __future__ import annotations

from pneumaroll.layout import CORNERS
from pneumaroll.parameters import PneumaticParams

from ..records.storage import write_figure
from .figure_style import OKABE_ITO, check_dpi

AXLE_SPACING = 3.0
"""Middle to rear axle in the drawing (a schematic, not to scale)."""
TRACK = 3.2
CORNER_POSITIONS = {"ml": (0.0, TRACK / 2), "mr": (0.0, -TRACK / 2),
                    "rl": (-AXLE_SPACING, TRACK / 2), "rr": (-AXLE_SPACING, -TRACK / 2)}
TANK_POSITION = (3.0, 0.0)

NODE_STYLES = {
    # kind: (marker, colour, size, caption)
    "airspring": ("o", OKABE_ITO["sky blue"], 1500, "airspring"),
    "volume": ("s", OKABE_ITO["bluish green"], 1100, "volume"),
    "junction": (".", OKABE_ITO["black"], 120, "tee"),
    "valve": ("D", OKABE_ITO["orange"], 700, "leveling valve"),
    "tank": ("h", OKABE_ITO["reddish purple"], 1300, "tank (check valve)"),
}


def layout_graph(layout):
    """The layout as a :class:`networkx.Graph`: nodes with ``kind`` (airspring, volume,
    junction, valve, tank), hose edges with ``hose``, ``diameter`` [m] and ``length`` [m],
    valve-port and supply edges with ``kind``."""
    import networkx as nx
    default = layout.defaults.get("hose_diameter", PneumaticParams().hose_diameter)
    graph = nx.Graph()
    for node in layout.nodes:
        graph.add_node(node.name, kind=node.kind, volume=node.volume)
    if layout.valves:
        graph.add_node("tank", kind="tank")
    for hose in layout.hoses:
        graph.add_edge(hose.a, hose.b, kind="hose", hose=hose.name, length=hose.length,
                       diameter=hose.diameter if hose.diameter is not None else default,
                       delay=hose.delay)
    for valve in layout.valves:
        graph.add_node(valve.name, kind="valve", sensor=valve.sensors)
        graph.add_edge(valve.name, valve.port, kind="port")
        graph.add_edge("tank", valve.name, kind="supply")
    return graph


def _delay_label(edge):
    """A hose's own transport delay as a label suffix: ``, delay L/c``, ``, delay 20 ms``."""
    delay = edge.get("delay")
    if delay is None or delay is False:
        return ""
    return ", delay L/c" if delay is True else f", delay {delay * 1e3:.3g} ms"


def positions(graph):
    """Node positions: corners and tank pinned; every other node at the mean of its
    neighbours (Tutte's barycentric embedding, solved as one linear system), then eased apart by
    a short ``networkx.spring_layout`` (seeded: the same layout is drawn the same way)."""
    import networkx as nx
    import numpy as np
    fixed = dict(CORNER_POSITIONS)
    if "tank" in graph:
        fixed["tank"] = TANK_POSITION
    free = [n for n in graph if n not in fixed]
    if not free:
        return fixed
    index = {n: k for k, n in enumerate(free)}
    A = np.zeros((len(free), len(free)))
    b = np.zeros((len(free), 2))
    for node in free:
        row = index[node]
        for other in graph[node]:
            A[row, row] += 1.0
            if other in fixed:
                b[row] += fixed[other]
            else:
                A[row, index[other]] -= 1.0
        if A[row, row] == 0:  # an isolated node (a validated layout has none)
            A[row, row], b[row] = 1.0, (0.0, 0.0)
    # A small pull towards the middle keeps the system regular for chains of free nodes.
    xy = np.linalg.solve(A + 1e-3 * np.eye(len(free)), b)
    start = dict(fixed)
    for node, (x, y) in zip(free, xy):
        jitter = 0.15 * (1 + index[node] % 3)
        start[node] = (x + jitter, y + (0.25 if y >= 0 else -0.25))
    return nx.spring_layout(graph, pos=start, fixed=list(fixed), seed=0, k=0.8, iterations=15)


def draw_layout(layout, path, dpi=200.0, creator=None):
    """Draw ``layout``'s schematic into ``path`` (png, svg or pdf, by suffix); returns it
    (``creator``: the file's metadata, see :func:`~..records.storage.write_figure`)."""
    check_dpi(dpi)  # bounded before anything is drawn (the figure's size is fixed)
    write_figure(path, layout_figure(layout), dpi=dpi, creator=creator)
    return path


def layout_figure(layout):
    """``layout``'s schematic as a :class:`matplotlib.figure.Figure` (hose labels with the gid
    ``hose-label-<hose>``, placed by :func:`place_hose_labels`)."""
    import networkx as nx
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    graph = layout_graph(layout)
    pos = positions(graph)
    fig = Figure(figsize=(8.5, 6.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    hoses = [(a, b) for a, b, d in graph.edges(data=True) if d["kind"] == "hose"]
    widths = [1.0 + 400 * graph.edges[e]["diameter"] for e in hoses]
    nx.draw_networkx_edges(graph, pos, edgelist=hoses, width=widths, ax=ax,
                           edge_color=OKABE_ITO["blue"])
    lines = [(a, b) for a, b, d in graph.edges(data=True) if d["kind"] in ("port", "supply")]
    nx.draw_networkx_edges(graph, pos, edgelist=lines, width=1.2, style="-.", ax=ax,
                           edge_color=OKABE_ITO["reddish purple"])
    for kind, (marker, colour, size, caption) in NODE_STYLES.items():
        nodes = [n for n, d in graph.nodes(data=True) if d["kind"] == kind]
        if nodes:
            nx.draw_networkx_nodes(graph, pos, nodelist=nodes, node_shape=marker, ax=ax,
                                   node_color=colour, node_size=size, label=caption)
    labels = {n: (f"{n}\n{d['volume'] * 1e3:.3g} L" if d.get("volume") else n)
              for n, d in graph.nodes(data=True) if d["kind"] != "junction"}
    names = nx.draw_networkx_labels(graph, pos, labels=labels, font_size=8, ax=ax)
    for valve in layout.valves:  # what each valve senses: a dashed arrow to each airspring
        for sensor in valve.sensors:  # (two: the arm senses their mean)
            ax.annotate("", xy=pos[sensor], xytext=pos[valve.name],
                        arrowprops=dict(arrowstyle="->", linestyle="--",
                                        color=OKABE_ITO["vermillion"], shrinkA=12, shrinkB=22,
                                        lw=1.2))
    ax.plot([], [], linestyle="--", color=OKABE_ITO["vermillion"], label="valve senses")
    ax.plot([], [], linestyle="-", color=OKABE_ITO["blue"], label="hose (width: diameter)")
    ax.plot([], [], linestyle="-.", color=OKABE_ITO["reddish purple"], label="supply / valve port")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, markerscale=0.5,
              frameon=False)
    ax.annotate("front", xy=(1.0, 0.02), xycoords="axes fraction", ha="right", fontsize=8)
    ax.set_title(f"layout {layout.name!r} (plan view, front to the right; "
                 f"{', '.join(CORNERS)}: airsprings)", fontsize=10, loc="left")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.15)
    ax.set_axis_off()
    fig.tight_layout()
    fig.canvas.draw()  # the final transforms, which the labels are placed in
    place_hose_labels(ax, graph, pos, hoses, list(names.values()))
    return fig


def node_extents(ax, graph, pos):
    """Each drawn node's marker as a display-coordinate box ``(x0, y0, x1, y1)`` (the marker
    drawn ``NODE_STYLES`` size, in points squared, across)."""
    boxes = {}
    for node, data in graph.nodes(data=True):
        half = NODE_STYLES[data["kind"]][2] ** 0.5 / 2 * ax.figure.dpi / 72
        x, y = ax.transData.transform(pos[node])
        boxes[node] = (x - half, y - half, x + half, y + half)
    return boxes


def _box_extent(text, renderer):
    """The display extent of a text's box (its padding included)."""
    text.update_bbox_position_size(renderer)
    return tuple(text.get_bbox_patch().get_window_extent(renderer).extents)


def _overlaps(a, b):
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


LABEL_STEPS = (0.0, 1.0, -1.0, 2.0, -2.0, 3.0, -3.0, 4.5, -4.5, 6.0, -6.0)
"""Offsets tried for a hose label, across the hose, in units of the label's own height."""


def place_hose_labels(ax, graph, pos, hoses, keep_clear=()):
    """Label each hose with its name, diameter and length on a white box drawn above the
    nodes: at the hose's midpoint, or moved across the hose (then with a thin leader line to
    it) until it covers no node marker, no other label and none of ``keep_clear`` (texts)."""
    import numpy as np
    renderer = ax.figure.canvas.get_renderer()
    to_data = ax.transData.inverted()
    taken = list(node_extents(ax, graph, pos).values())
    taken += [tuple(t.get_window_extent(renderer).extents) for t in keep_clear]
    style = dict(ha="center", va="center", fontsize=7, zorder=5,
                 bbox=dict(boxstyle="round,pad=0.2", facecolor="white", edgecolor="0.75",
                           linewidth=0.5))
    placed = []
    for a, b in hoses:
        edge = graph.edges[a, b]
        text = (f"{edge['hose']}\n{edge['diameter'] * 1e3:.4g} mm, {edge['length']:.3g} m"
                f"{_delay_label(edge)}")
        ends = ax.transData.transform([pos[a], pos[b]])
        middle = ends.mean(axis=0)
        along = ends[1] - ends[0]
        normal = np.array([-along[1], along[0]]) / max(float(np.hypot(*along)), 1e-9)
        trial = ax.text(*to_data.transform(middle), text, **style)
        height = trial.get_window_extent(renderer).height
        for step in LABEL_STEPS:
            trial.set_position(to_data.transform(middle + normal * step * 1.1 * height))
            box = _box_extent(trial, renderer)
            if not any(_overlaps(box, other) for other in taken):
                break
        where = trial.get_position()
        trial.remove()
        leader = dict(arrowprops=dict(arrowstyle="-", color="0.5", lw=0.6, shrinkA=0,
                                      shrinkB=0)) if step else {}
        label = ax.annotate(text, xy=tuple(to_data.transform(middle)), xytext=where,
                            gid=f"hose-label-{edge['hose']}", annotation_clip=False,
                            **style, **leader)
        taken.append(box)
        placed.append(label)
    return placed
