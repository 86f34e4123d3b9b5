"""Figures mirroring the paper's (OE against balanced), in the paper's units."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from pneumaroll.units import INCH, LBF, PSI  # noqa: E402

from .storage import write_figure  # noqa: E402

STYLE = {"oe": dict(color="tab:red", label="OE"), "balanced": dict(color="tab:blue", label="balanced")}
LINES = ["-", "--", ":", "-."]

# Figure sets per scenario kind: (file stem, paper figure, [(panel title, [signals])]).
VEHICLE_FIGURES = [
    ("fig15_16_pressures", "Fig 15/16 (a, b)", [
        ("Airspring pressure, left side", ["pneumatics.p_ml", "pneumatics.p_rl"]),
        ("Airspring pressure, right side", ["pneumatics.p_mr", "pneumatics.p_rr"])]),
    ("fig15_16_forces", "Fig 15/16 (c, d)", [
        ("Airspring force, left side", ["pneumatics.F_ml", "pneumatics.F_rl"]),
        ("Airspring force, right side", ["pneumatics.F_mr", "pneumatics.F_rr"])]),
    ("fig17_deflections", "Fig 17", [
        ("Suspension deflection (compression), left side", ["truck.x_ml", "truck.x_rl"]),
        ("Suspension deflection (compression), right side", ["truck.x_mr", "truck.x_rr"])]),
    ("fig18_valve_flows", "Fig 18", [("Net mass flow at the leveling valves", ["pneumatics.mdot_*"])]),
    ("fig19_roll_pitch", "Fig 19", [("Roll angle", ["truck.roll"]), ("Pitch angle", ["truck.pitch"])]),
]
BUMP_FIGURES = [
    ("fig10_deflections", "Fig 10", [("Deflection, middle axle", ["truck.x_ml", "truck.x_mr"]),
                                     ("Deflection, rear axle", ["truck.x_rl", "truck.x_rr"])]),
    ("fig11_pressures", "Fig 11", [("Airspring pressure", ["pneumatics.p_ml", "pneumatics.p_rl"])]),
    ("fig12_valve_flows", "Fig 12", [("Net mass flow at the leveling valves", ["pneumatics.mdot_*"])]),
]


def _expand(result, names):
    out = []
    for n in names:
        if n.endswith("*"):
            out += [m for m in result.names if m.startswith(n[:-1])]
        elif n in result:
            out.append(n)
    return out


def _finish(fig, title, path):
    """Title, layout, atomic save, and release of the figure's memory."""
    fig.suptitle(title)
    fig.tight_layout()
    write_figure(path, fig)
    plt.close(fig)


def overlay(results, panels, title, path):
    """One figure, one panel per entry, every layout's signals overlaid; saved atomically."""
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 3.2 * len(panels)), squeeze=False)
    for ax, (panel_title, names) in zip(axes[:, 0], panels):
        for layout, result in results.items():
            for i, name in enumerate(_expand(result, names)):
                values, unit = result.in_display_units(name)
                ax.plot(result.time, values, LINES[i % len(LINES)], color=STYLE[layout]["color"],
                        label=f"{STYLE[layout]['label']} {name.split('.')[-1]}", lw=1.4)
                ax.set_ylabel(unit)
        ax.set_title(panel_title)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
    axes[-1, 0].set_xlabel("time [s]")
    _finish(fig, title, path)


def airspring_bench_figure(results, path):
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for layout, r in results.items():
        x = r["bench.x"] / INCH
        kw = dict(color=STYLE[layout]["color"], label=STYLE[layout]["label"])
        axes[0].plot(x, r["bench.V"] / INCH**3, **kw)
        axes[1].plot(x, (r["bench.p"] - r.metadata.get("p_atm", 101325.0)) / PSI, **kw)
        axes[2].plot(x, r["bench.F"] / LBF, **kw)
    for ax, label in zip(axes, ("volume [in3]", "pressure [psig]", "force [lbf]")):
        ax.set_xlabel("deflection (compression) [in]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend()
    _finish(fig, "Airspring bench (paper Fig 6): closed spring, 70 psig at 10 in", path)


def valve_bench_figure(results, path):
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    for layout, r in results.items():
        arm = r["bench.arm"] / INCH
        color = STYLE[layout]["color"]
        for i, name in enumerate(n for n in r.names if n.startswith("bench.mdot_T_")):
            label = name.rsplit("_", 1)[-1]
            axes[0].plot(arm, r[name] * 1e3, LINES[i], color=color, label=f"{STYLE[layout]['label']} T, A at {label}")
            axes[0].plot(arm, r[name.replace("_T_", "_P_")] * 1e3, LINES[i], color=color, alpha=0.5,
                         label=f"{STYLE[layout]['label']} P, A at {label}")
        axes[1].plot(arm, r["bench.area_P"] * 1e6, "-", color=color, label=f"{STYLE[layout]['label']} P->A")
        axes[1].plot(arm, r["bench.area_T"] * 1e6, "--", color=color, label=f"{STYLE[layout]['label']} A->T")
    axes[0].set_ylabel("mass flow [g/s] (P: P->A positive)")
    axes[1].set_ylabel("flow area [mm2]")
    for ax in axes:
        ax.set_xlabel("arm position (sensed compression) [in]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    _finish(fig, "Leveling-valve bench (paper Fig 8): P and T at atmosphere", path)


def run_figures(result, out_dir):
    """The plots of a single run (``pneumaroll run``), by the run's scenario kind."""
    from pathlib import Path
    layout = result.metadata.get("suspension", "balanced")
    RUN_FIGURES[result.metadata.get("scenario_kind", "vehicle")]({layout: result}, Path(out_dir))


def _vehicle_run_figures(results, out_dir):
    result = next(iter(results.values()))
    name = result.metadata.get("scenario", "")
    for stem, paper, panels in (BUMP_FIGURES if name == "bump" else VEHICLE_FIGURES):
        overlay(results, panels, f"{name}: {paper}", out_dir / f"{stem}.png")


RUN_FIGURES = {
    "vehicle": _vehicle_run_figures,
    "airspring-bench": lambda results, out_dir: airspring_bench_figure(
        results, out_dir / "airspring_bench.png"),
    "valve-bench": lambda results, out_dir: valve_bench_figure(
        results, out_dir / "valve_bench.png"),
}
"""The figures ``pneumaroll run`` draws, by scenario kind."""


def vehicle_comparison_figures(scenario, results, folder):
    """The paper's figures of a vehicle scenario, OE against balanced."""
    figures = BUMP_FIGURES if scenario.name == "bump" else VEHICLE_FIGURES
    for stem, paper, panels in figures:
        overlay(results, panels, f"{scenario.name}: {paper}, OE against balanced",
                folder / f"{stem}.png")


COMPARISON_FIGURES = {
    "vehicle": vehicle_comparison_figures,
    "airspring-bench": lambda scenario, results, folder: airspring_bench_figure(
        results, folder / "fig06_airspring_bench.png"),
    "valve-bench": lambda scenario, results, folder: valve_bench_figure(
        results, folder / "fig08_valve_bench.png"),
}
"""The figures ``pneumaroll compare`` draws, by scenario kind."""
