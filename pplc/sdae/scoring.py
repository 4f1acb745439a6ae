"""Table 1 of the ``sdae`` stage: how much of the held-out rows the code gives back.

The SDAE's reconstruction is scored beside its linear floor, PCA to as many
components as the code has elements, by eq. 25-28 on the standardised channels (so the
channels weigh equally) and per physical channel. The floor sees only the
channels the SDAE encodes: the explicit ones pass to both unchanged, so both
get the same budget. With the reward spec the *focus* channels are scored once
more: their R² and whether the decoded held-out rows still show the logged
violations (:mod:`pplc.reward.fidelity`), beside what a mild denoiser of the
logs keeps of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pplc.metrics import METRIC_NAMES, per_column, regression_metrics
from pplc.reward.fidelity import MIN_SUPPORT, flat_fidelity, limit_fidelity
from pplc.reward.spec import RewardSpec


@dataclass(frozen=True)
class Reconstruction:
    """The rows, their codes and their reconstructions by the SDAE and by its PCA floor."""

    X: np.ndarray  # the rows, physical units
    Z: np.ndarray  # the rows standardised by the SDAE's training-row scaler
    mean: np.ndarray
    scale: np.ndarray
    codes: np.ndarray  # the learned code, then the explicit channels (standardised)
    sdae: np.ndarray  # the rows encoded and decoded, physical units
    pca: np.ndarray  # the rows through the PCA floor, physical units
    pca_explained: float  # the floor's explained variance ratio on the training rows

    @classmethod
    def of(cls, model, X: np.ndarray, channels, explicit, n_train: int, seed: int) -> Reconstruction:
        """Encode and decode ``X`` with the fitted ``model``; fit the floor on the first ``n_train`` rows."""
        from sklearn.decomposition import PCA

        codes = model.encode(X)
        rec = model.decode(codes)
        mean, scale = model.mean_, model.scale_
        Z = (X - mean) / scale
        enc = [i for i, c in enumerate(channels) if c not in explicit]
        pca = PCA(n_components=min(model.code_dim, len(enc)), svd_solver="full", random_state=seed)
        pca.fit(Z[:n_train, enc])
        rec_pca = X.copy()
        rec_pca[:, enc] = pca.inverse_transform(pca.transform(Z[:, enc])) * scale[enc] + mean[enc]
        return cls(X, Z, mean, scale, codes, rec, rec_pca, float(np.sum(pca.explained_variance_ratio_)))


def _score(recon: Reconstruction, reconstructed: np.ndarray, rows: slice, channels) -> dict:
    """Eq. 25-28 of ``reconstructed`` on ``rows``: standardised (channels weigh equally) and per channel."""
    m = regression_metrics(recon.Z[rows], (reconstructed[rows] - recon.mean) / recon.scale)
    pc = per_column(recon.X[rows], reconstructed[rows])
    m["physical"] = {c: {k: float(pc[k][i]) for k in METRIC_NAMES} for i, c in enumerate(channels)}
    return m


@dataclass(frozen=True)
class Table1:
    """Eq. 25-28 of the SDAE and of its PCA floor, held out and on the training rows."""

    channels: list[str]
    sdae: dict  # held out
    sdae_train: dict
    pca: dict  # held out
    pca_train: dict
    pca_explained: float
    #: The channels that never change in the held-out rows (a flag of an operation that the held-out
    #: hours happen not to hold): eq. 27's R² is undefined on them, 0 or 1 by scikit-learn's
    #: convention, which measures nothing; :attr:`r2_varying` leaves them out.
    constant: list[str]

    @classmethod
    def score(cls, recon: Reconstruction, channels: list[str], n_train: int) -> Table1:
        """Score ``recon``: the first ``n_train`` rows are the training rows, the rest held out."""
        test, train = slice(n_train, None), slice(0, n_train)
        constant = [c for i, c in enumerate(channels) if np.ptp(recon.X[n_train:, i]) == 0]
        return cls(
            channels,
            _score(recon, recon.sdae, test, channels),
            _score(recon, recon.sdae, train, channels),
            _score(recon, recon.pca, test, channels),
            _score(recon, recon.pca, train, channels),
            recon.pca_explained,
            constant,
        )

    def r2(self, channel: str) -> float:
        """The SDAE's held-out R² of ``channel`` (physical units)."""
        return self.sdae["physical"][channel]["r2"]

    def pca_r2(self, channel: str) -> float:
        """The PCA floor's held-out R² of ``channel`` (physical units)."""
        return self.pca["physical"][channel]["r2"]

    @property
    def r2_varying(self) -> float:
        """The mean held-out R² over the channels that vary held out (reported beside the mean over all)."""
        varying = [c for c in self.channels if c not in self.constant]
        return float(np.mean([self.r2(c) for c in varying])) if varying else float("nan")

    @property
    def r2_min_channel(self) -> float:
        """The worst channel's held-out R²."""
        return float(min(self.r2(c) for c in self.channels))

    def document(self) -> dict:
        """Table 1 as ``metrics.json`` opens it: standardised, per channel, the floor, the training rows."""
        std_only = {k: self.sdae[k] for k in METRIC_NAMES}
        return {
            **std_only,
            "standardized": std_only,
            "r2_varying": self.r2_varying,
            "constant_held_out": self.constant,
            "physical": self.sdae["physical"],
            "pca": {
                **{k: self.pca[k] for k in METRIC_NAMES},
                "physical": self.pca["physical"],
                "train": {k: self.pca_train[k] for k in METRIC_NAMES},
                "explained_variance_ratio": self.pca_explained,
            },
            "train": {k: self.sdae_train[k] for k in METRIC_NAMES},
        }

    def flat(self, target: str) -> dict[str, float]:
        """Table 1 as the tracker's flat metrics; the target's own scores when it is among the channels."""
        flat = {k: self.sdae[k] for k in METRIC_NAMES}
        flat.update({f"pca_{k}": self.pca[k] for k in METRIC_NAMES})
        flat.update({f"train_{k}": self.sdae_train[k] for k in METRIC_NAMES})
        flat.update({f"pca_train_{k}": self.pca_train[k] for k in METRIC_NAMES})
        if target in self.channels:
            flat.update({f"target_{k}": self.sdae["physical"][target][k] for k in METRIC_NAMES})
            flat.update({f"pca_target_{k}": self.pca["physical"][target][k] for k in METRIC_NAMES})
        flat["r2_min_channel"] = self.r2_min_channel
        flat["r2_varying"] = self.r2_varying
        flat["n_constant_held_out"] = float(len(self.constant))
        flat.update({f"r2_{c}": self.r2(c) for c in self.channels})
        return flat


def median_3s(h: np.ndarray, runs: np.ndarray) -> np.ndarray:
    """``h`` through a centred 3-s running median within each run: a mild denoiser of the logs."""
    smooth = (
        pd.DataFrame(h).groupby(runs).transform(lambda s: s.rolling(3, center=True, min_periods=1).median())
    )
    return smooth.to_numpy()


def focus_limits(
    table: Table1,
    focus: list[str],
    spec: RewardSpec | None,
    logged: np.ndarray,
    decoded: np.ndarray,
    runs: np.ndarray,
    carried: bool,
) -> dict | None:
    """The focus channels' held-out R² and, with the spec, the violations kept after decoding.

    ``logged`` and ``decoded`` are the held-out rows of the spec's channels as logged and as encoded
    and decoded, ``runs`` their runs; ``carried``: the safety channels are carried explicitly.
    The reference, the logs through :func:`median_3s`: seconds that flicker across a threshold with
    the measurement noise are lost by it, as by any denoising reconstruction.
    None without focus channels.
    """
    if not focus:
        return None
    r2_focus = {c: table.r2(c) for c in focus}
    limits = {"focus_channels": focus, "r2": r2_focus, "r2_min": float(min(r2_focus.values()))}
    if spec is not None:
        limits["decoded"] = limit_fidelity(spec, logged, decoded)
        limits["logs_median_3s"] = limit_fidelity(spec, logged, median_3s(logged, runs))
        limits["definition"] = (
            "held-out rows: the logged safety channels and the same rows encoded and decoded, each "
            "judged by the reward's thresholds; recall = seconds violated in both / in the logs, "
            f"precision = / after decoding; concerns with fewer than {MIN_SUPPORT} logged seconds are "
            "not scored; 'logs_median_3s': the same for the logs through a centred 3-s running median "
            "(per run), what a mild denoiser keeps of the logged violations"
            + ("; the safety channels are carried explicitly, so decoding gives them back exactly"
               if carried else "")
        )  # fmt: skip
    return limits


def flat_limits(limits: dict, concerns) -> dict[str, float]:
    """:func:`focus_limits` as the tracker's flat metrics (``concerns``: the spec's, read with it only)."""
    flat = {"limits_r2_min": limits["r2_min"]}
    if "decoded" in limits:
        flat.update(flat_fidelity(limits["decoded"], "limits_decoded", concerns))
        flat.update(flat_fidelity(limits["logs_median_3s"], "limits_logs_median_3s", concerns))
    return flat
