"""The right-hand panel: the live plots, the taxel heatmap and the features of the trial shown."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser

from workbench.web import figures, geometry
from workbench.web.trial_worker import TrialRecording

DEG = 180.0 / math.pi

#: Live plots: key -> (title, [(column, label, colour, dashed, scale)]).
PLOTS: dict[str, tuple[str, list[tuple[str, str, str, bool, float]]]] = {
    "forces": ("Fingertip forces and set-points (N)", [
        ("f_thumb_n", "thumb", "#1f77b4", False, 1.0),
        ("f_thumb_ref_n", "thumb set-point", "#1f77b4", True, 1.0),
        ("f_middle_n", "middle", "#d62728", False, 1.0),
        ("f_middle_ref_n", "middle set-point", "#d62728", True, 1.0),
    ]),
    "grip": ("Grip strength g = (f_th + f_mid)/2 (N)", [
        ("grip_n", "g", "#2ca02c", False, 1.0),
        ("grip_ref_n", "set-point", "#2ca02c", True, 1.0),
    ]),
    "alpha": ("Object position α_o and its reference (deg)", [
        ("alpha_rad", "α_o", "#9467bd", False, DEG),
        ("alpha_ref_rad", "α_o^r", "#9467bd", True, DEG),
    ]),
    "pinch_joints": ("Thumb and middle joints (deg)", [
        (f"enc_{c}_deg", c, col, False, 1.0)
        for c, col in zip(geometry.PINCH_CHANNELS, ("#1f77b4", "#4a98d0", "#9cc7ea", "#d62728", "#e3676a", "#f0a8a9"))
    ]),
    "wrap_joints": ("Index, ring and little joints (deg)", [
        (f"enc_{c}_deg", c, col, False, 1.0)
        for c, col in zip(geometry.WRAP_CHANNELS, ("#ff7f0e", "#ffa54f", "#ffcb94", "#8c564b", "#b07b70",
                                                     "#d4a79e", "#17becf", "#5ad4e0", "#9ee8f0"))
    ]),
}


def plot_series(rows: list[dict[str, Any]], key: str) -> tuple[np.ndarray, ...]:
    """Plot arrays (t, y...) of a plot, at least one point long (uPlot ignores updates of a chart created
    empty). The alpha plot starts at first contact: before it, alpha_o and its reference are undefined."""
    _, spec = PLOTS[key]
    if key == "alpha":
        rows = [r for r in rows if np.isfinite(float(r.get("alpha_ref_rad", math.nan)))]
    if not rows:
        blank = math.pi / 2 if key == "alpha" else 0.0  # alpha_o = 90 deg: the object centred between the fingers
        rows = [{"t_s": 0.0, **{c: blank for c, *_ in spec}}]
    t = np.array([float(r["t_s"]) for r in rows], dtype=float)
    ys = [np.nan_to_num(a, nan=0.0) for a in geometry.series_arrays(rows, tuple(c for c, *_ in spec))]
    ys = [y * s for y, (_, _, _, _, s) in zip(ys, spec)]
    return (t, *ys)



class PlotsPanel:
    """The live plots and taxel heatmap of a `workbench.web.session.Session`."""

    def _build_plots(self, gui: viser.GuiApi) -> None:
        self.plots: dict[str, Any] = {}
        for key, (title, spec) in PLOTS.items():
            series = [{"label": "t (s)"}] + [
                {"label": label, "stroke": color, "width": 1.6, **({"dash": [6, 4]} if dashed else {})}
                for _, label, color, dashed, _ in spec
            ]
            self.plots[key] = gui.add_uplot(plot_series([], key), tuple(series), title=title,
                                            scales={"x": {"time": False}}, aspect=2.2,
                                            legend={"show": True, "live": False})
        gui.add_markdown("**Taxels, thumb (left) and middle (right)**: unrolled fingertips, base left, tip "
                         "right, pad in the middle row; pale 0, dark red 255 counts.")
        self.heatmap = gui.add_image(geometry.taxel_heatmap({"thumb": np.zeros(12), "middle": np.zeros(12)}),
                                     format="png")



def summary_markdown(rec: TrialRecording) -> str:
    s = rec.summary
    head = [f"**{rec.request.label()}**: {rec.status}" + (f" ({rec.message})" if rec.message else "")]
    if s.get("phase_end_s"):
        head.append("phase ends (s): " + ", ".join(f"{p} {t:.2f}" for p, t in s["phase_end_s"].items()
                                                  if p not in ("open", "place")))
    if s.get("wall_time_s"):
        head.append(f"simulated {s.get('sim_time_s', 0):.2f} s in {s['wall_time_s']:.2f} s of wall time")
    return "\n\n".join(head) + "\n\n" + figures.features_markdown(s)
