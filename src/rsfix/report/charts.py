"""The report's charts, drawn by matplotlib (the optional extra ``rsfix[report]``) as PNG bytes."""

from __future__ import annotations

import io

import numpy as np

from ..errors import InputError
from ..options import CorrectedBy

__all__ = ["require_matplotlib", "motion_chart", "path_chart", "gyro_chart"]


def require_matplotlib():
    """``matplotlib.pyplot`` on the Agg backend, or InputError saying how to install it."""
    try:
        import matplotlib

        matplotlib.use("Agg", force=True)
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("--report draws its charts with matplotlib, which is not installed: "
                         "pip install matplotlib (in a checkout of rsfix: pip install '.[report]')") from None
    return plt


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    require_matplotlib().close(fig)
    return buf.getvalue()


def _mark_cuts(ax, motions) -> None:
    """A dashed line at each shot's first frame."""
    for m in motions:
        if m.shot_start:
            ax.axvline(m.time_s, color="0.4", ls="--", lw=1)


def motion_chart(motions) -> bytes:
    """Each frame's velocity (x, y; px/s) and acceleration over time, with the frames left uncorrected,
    the frames whose own estimate was dropped (their velocity comes from their neighbours) and the cuts."""
    plt = require_matplotlib()
    t = np.array([m.time_s for m in motions])
    v = np.array([m.velocity_px_s for m in motions])
    a = np.array([m.acceleration_px_s2 for m in motions])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6), sharex=True, constrained_layout=True)
    top.plot(t, v[:, 0], label="vx", color="tab:blue")
    top.plot(t, v[:, 1], label="vy", color="tab:orange")
    bad = np.array([not m.valid for m in motions])
    gyro = np.array([m.corrected_by in (CorrectedBy.GYRO, CorrectedBy.GYRO_DENSE) for m in motions])
    # a frame along the gyro has no vision displacement of its own: not "dropped"
    dropped = np.array([m.valid and m.displacement_px is None and k < len(motions) - 1 and not gyro[k]
                        for k, m in enumerate(motions)])
    if bad.any():
        top.plot(t[bad], np.zeros(bad.sum()), "x", color="tab:red", ms=8, label="left uncorrected")
    if dropped.any():
        top.plot(t[dropped], v[dropped, 0], "o", mfc="none", color="tab:purple",
                 label="estimate dropped (velocity from its neighbours)")
    for ax in (top, bottom):
        _mark_cuts(ax, motions)
    top.set_ylabel("velocity (px/s)")
    top.legend(loc="best", fontsize=8)
    bottom.plot(t, a[:, 0], label="ax", color="tab:blue")
    bottom.plot(t, a[:, 1], label="ay", color="tab:orange")
    bottom.set_ylabel("acceleration (px/s²)")
    if gyro.any():
        bottom.text(0.01, 0.95, f"{int(gyro.sum())} of {len(motions)} frames corrected along the gyro, row by row: "
                    "their velocity is the gyro's\nat the frame's centre, and they have no acceleration of their own "
                    "(0 here)", transform=bottom.transAxes, va="top", fontsize=8, color="0.3")
    bottom.set_xlabel("time (s); dashed: cuts")
    bottom.legend(loc="best", fontsize=8)
    return _png(fig)


def path_chart(motions) -> bytes:
    """The measured and the smoothed camera path (stabilisation), x and y in px, and the cuts."""
    plt = require_matplotlib()
    t = np.array([m.time_s for m in motions])
    cam = np.array([m.camera_px for m in motions])
    smooth = np.array([m.smoothed_px for m in motions])
    fig, ax = plt.subplots(figsize=(10, 3.5), constrained_layout=True)
    for c, name, colour in ((0, "x", "tab:blue"), (1, "y", "tab:orange")):
        ax.plot(t, cam[:, c], color=colour, lw=1, alpha=0.6, label=f"measured {name}")
        ax.plot(t, smooth[:, c], color=colour, lw=2, label=f"smoothed {name}")
    _mark_cuts(ax, motions)  # the smoothing restarts there
    ax.set_xlabel("time (s); dashed: cuts")
    ax.set_ylabel("camera path (px)")
    ax.legend(loc="best", fontsize=8, ncol=2)
    return _png(fig)


def gyro_chart(check) -> bytes:
    """The picture a gyro's sync is checked by (:class:`rsfix.gyro.sync.BandCheck`): each band's measured
    displacement from one frame to the next (dots) beside the one the synchronised gyro predicts (line), x and y
    (px, the scan-oriented frame), over the time its rows were read."""
    plt = require_matplotlib()
    order = np.argsort(check.t_s, kind="stable")
    t = check.t_s[order] - check.t_s[order[0]]  # from the first band (a log's clock may count from boot)
    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True, constrained_layout=True)
    for c, (ax, name) in enumerate(zip(axes, ("x", "y"))):
        ax.plot(t, check.measured_px[order, c], ".", ms=3, color="tab:blue", label=f"measured d{name} (bands)")
        ax.plot(t, check.predicted_px[order, c], "-", lw=1, color="tab:red", label=f"gyro-predicted d{name}")
        ax.set_ylabel(f"d{name} (px)")
        ax.legend(loc="best", fontsize=8)
    axes[0].set_title(f"band motion after sync: {check.residual_px:.2f} px rms left", fontsize=10)
    axes[1].set_xlabel("when the band was read (s from the first)")
    return _png(fig)
