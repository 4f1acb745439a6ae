"""Fig. 11: training and held-out loss and held-out accuracy per epoch."""

from __future__ import annotations

import pandas as pd

from pplc.plots import subplots

COLORS = {"improved": "C0", "conventional": "C3"}


def _accuracy_note(tol: float) -> str:
    return (
        "accuracy: share of held-out one-step predictions whose\n"
        f"every code is within ±{tol:g} training std of the truth"
    )


def _draw(ax_loss, ax_acc, curve: pd.DataFrame, label: str, color: str) -> None:
    ep = curve["epoch"]
    ax_loss.plot(ep, curve["train_loss"], color=color, lw=1.6, marker=".", label=f"{label}: training")
    ax_loss.plot(ep, curve["val_loss"], color=color, lw=1.6, ls="--", marker=".", label=f"{label}: held-out")
    ax_acc.plot(ep, curve["val_accuracy"], color=color, lw=1.6, marker=".", label=f"{label}: held-out")


def _style(ax_loss, ax_acc, tol: float | None) -> None:
    from matplotlib.ticker import FormatStrFormatter

    ax_loss.set_yscale("log")
    ax_loss.yaxis.set_major_formatter(FormatStrFormatter("%.2g"))
    ax_loss.yaxis.set_minor_formatter(FormatStrFormatter("%.2g"))
    ax_loss.set_title("training and held-out loss", fontsize=8.5)
    ax_loss.set_xlabel("epoch")
    ax_loss.set_ylabel("loss: MSE of the normalised one-step change")
    ax_loss.grid(alpha=0.3, which="both")
    ax_loss.legend(fontsize=8)
    ax_acc.set_xlabel("epoch")
    ax_acc.set_ylabel("held-out accuracy")
    ax_acc.set_ylim(0, 1.02)
    ax_acc.grid(alpha=0.3)
    ax_acc.legend(fontsize=8, loc="lower right")
    if tol is not None:
        ax_acc.set_title(_accuracy_note(tol), fontsize=8.5)


def plot_fig11(
    curve: pd.DataFrame, arch: str, tol: float, k: int = 1, persistence_accuracy: float | None = None
):
    """One architecture: loss (left, log scale) and accuracy (right) per epoch; K > 1: members averaged."""
    fig, (ax_loss, ax_acc) = subplots(1, 2, figsize=(11, 4.2))
    label = f"{arch} (mean of {k} members)" if k > 1 else arch
    _draw(ax_loss, ax_acc, curve, label, COLORS.get(arch, "C2"))
    if k > 1 and "ensemble_val_accuracy" in curve:
        ax_acc.plot(
            curve["epoch"], curve["ensemble_val_accuracy"], color="k", lw=1.2, label=f"ensemble mean (K={k})"
        )
    if persistence_accuracy is not None:
        ax_acc.axhline(persistence_accuracy, color="0.5", ls=":", label="persistence: next = last")
    _style(ax_loss, ax_acc, tol)
    fig.suptitle(f"Dynamics model, {arch} CNN: training curves (source Fig. 11)", fontsize=10)
    fig.tight_layout()
    return fig


def plot_fig11_compare(curves: dict[str, pd.DataFrame], tol: float | None = None):
    """Both architectures side by side: loss (left) and accuracy (right) per epoch (source Fig. 11).

    ``curves`` maps an architecture name to its ``curve.csv`` frame. ``tol`` only
    labels the accuracy definition; by default it is read from the frames'
    ``accuracy_tolerance`` column.
    """
    fig, (ax_loss, ax_acc) = subplots(1, 2, figsize=(11, 4.2))
    for i, (name, curve) in enumerate(curves.items()):
        _draw(ax_loss, ax_acc, curve, name, COLORS.get(name, f"C{i + 4}"))
        if tol is None and "accuracy_tolerance" in curve and len(curve):
            tol = float(curve["accuracy_tolerance"].iloc[0])
    _style(ax_loss, ax_acc, tol)
    fig.suptitle("Dynamics models: improved vs conventional CNN (source Fig. 11)", fontsize=10)
    fig.tight_layout()
    return fig
