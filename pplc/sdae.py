"""Stacked denoising autoencoder (SDAE): feature extraction of source §3.1.2, Table 1.

The screened state channels (slurry concentration and the channels related to
it; never the swing-speed action) are compressed into a ``code_dim``-element
feature vector (7 in the source study) that the dynamics model and the agents
work in.

Architecture (``hidden=(64, 32)``, ``code_dim=7``, k input channels)::

    encoder  k ─tanh→ 64 ─tanh→ 32 ─linear→ 7      (the code)
    decoder  7 ─tanh→ 32 ─tanh→ 64 ─linear→ k

tanh keeps every hidden unit bounded and smooth (the decoder is later driven
by codes that a learned model predicts, so a smooth, bounded decoder is the
safer choice); the code layer and the output layer are linear, so the code is
not squashed and the output can reach any standardised value.

Training, with ``x`` the channels standardised by the training rows' mean and
standard deviation, and ``h₀ = x``:

1. *Greedy layer-wise pre-training.* For layer ``l`` (encoder layer ``l`` with
   its mirror decoder layer) the input is the clean output ``h_l`` of the
   already trained layers below; it is corrupted,
   ``h̃_l = m ⊙ (h_l + ε)``, ``ε ~ N(0, noise_std²)``, ``m ~ Bernoulli(1 −
   mask_fraction)`` (masking noise sets an entry to 0, the training mean),
   and the pair is trained to reconstruct the clean input:
   ``min ‖dec_l(enc_l(h̃_l)) − h_l‖²``.
2. *Fine-tuning.* The whole stack is trained end to end on the same corruption
   of ``x``: ``min ‖dec(enc(x̃)) − x‖²``, Adam, cosine-decayed learning rate.

Losses are mean squared errors in standardised units, so every channel weighs
the same. Nothing is selected on held-out data: ``fit(X, X_val)`` only
*reports* the clean reconstruction loss on ``X_val`` per epoch (the curve).

Table 1 reports MAE, RMSE, R² and EVS (eq. 25-28, ``pplc.metrics``) of the
reconstruction on held-out data; ``run_sdae`` adds the same metrics for PCA to
``code_dim`` components, the linear floor the SDAE has to beat.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from torch import nn

from pplc.io import atomic_path, read_json, save_figure, write_csv, write_json, write_parquet
from pplc.metrics import METRIC_NAMES, per_column, regression_metrics
from pplc.seeding import torch_session

FORMAT = "pplc.sdae"
FORMAT_VERSION = 1

#: Hyper-parameters of ``SDAE`` that ``run_sdae``'s ``params`` may set.
HYPER_PARAMETERS = (
    "hidden",
    "code_dim",
    "noise_std",
    "mask_fraction",
    "pretrain_epochs",
    "finetune_epochs",
    "batch_size",
    "lr",
    "weight_decay",
)


# --------------------------------------------------------------------------- #
# torch helpers
# --------------------------------------------------------------------------- #


class _Stack(nn.Module):
    """Encoder and decoder as lists of ``nn.Linear``; tanh between, linear ends."""

    def __init__(self, n_in: int, hidden: Sequence[int], code_dim: int):
        super().__init__()
        widths = [n_in, *hidden, code_dim]
        self.encoder = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:]))
        rev = widths[::-1]
        self.decoder = nn.ModuleList(nn.Linear(a, b) for a, b in zip(rev[:-1], rev[1:]))

    @property
    def depth(self) -> int:
        return len(self.encoder)

    # encoder layer k is linear only for the code layer; decoder layer j only for the output
    def enc_layer(self, k: int, h: torch.Tensor) -> torch.Tensor:
        z = self.encoder[k](h)
        return z if k == self.depth - 1 else torch.tanh(z)

    def dec_layer(self, j: int, h: torch.Tensor) -> torch.Tensor:
        z = self.decoder[j](h)
        return z if j == self.depth - 1 else torch.tanh(z)

    def encode(self, x: torch.Tensor, upto: int | None = None) -> torch.Tensor:
        for k in range(self.depth if upto is None else upto):
            x = self.enc_layer(k, x)
        return x

    def decode(self, c: torch.Tensor) -> torch.Tensor:
        for j in range(self.depth):
            c = self.dec_layer(j, c)
        return c

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decode(self.encode(x))


# --------------------------------------------------------------------------- #
# the estimator
# --------------------------------------------------------------------------- #
class SDAE:
    """Stacked denoising autoencoder on physical-unit channels (scikit-learn style).

    Parameters
    ----------
    hidden : widths of the hidden layers between input and code, outermost first.
    code_dim : length of the code (feature vector); 7 in the source study.
    noise_std : std of the additive Gaussian corruption, in standardised units.
    mask_fraction : fraction of entries set to 0 (masking noise) in corruption.
    pretrain_epochs : epochs of greedy pre-training per layer (0 skips it).
    finetune_epochs : epochs of end-to-end fine-tuning.
    batch_size, lr, weight_decay : Adam's mini-batch size, step size, L2 penalty.
    seed : seeds initialisation, shuffling and corruption.
    threads : torch threads while fitting.
    """

    def __init__(
        self,
        hidden: Sequence[int] = (64, 32),
        code_dim: int = 7,
        noise_std: float = 0.1,
        mask_fraction: float = 0.05,
        pretrain_epochs: int = 10,
        finetune_epochs: int = 100,
        batch_size: int = 256,
        lr: float = 3e-3,
        weight_decay: float = 1e-6,
        seed: int = 0,
        threads: int = 1,
    ):
        self.hidden = tuple(int(h) for h in hidden)
        self.code_dim = int(code_dim)
        self.noise_std = float(noise_std)
        self.mask_fraction = float(mask_fraction)
        self.pretrain_epochs = int(pretrain_epochs)
        self.finetune_epochs = int(finetune_epochs)
        self.batch_size = int(batch_size)
        self.lr = float(lr)
        self.weight_decay = float(weight_decay)
        self.seed = int(seed)
        self.threads = int(threads)

    def get_params(self) -> dict:
        """Hyper-parameters as plain python values (``hidden`` as a list)."""
        return {
            "hidden": list(self.hidden),
            "code_dim": self.code_dim,
            "noise_std": self.noise_std,
            "mask_fraction": self.mask_fraction,
            "pretrain_epochs": self.pretrain_epochs,
            "finetune_epochs": self.finetune_epochs,
            "batch_size": self.batch_size,
            "lr": self.lr,
            "weight_decay": self.weight_decay,
            "seed": self.seed,
            "threads": self.threads,
        }

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"SDAE({args})"

    # ---- input handling ------------------------------------------------------
    def _as_array(self, X, fitting: bool = False) -> np.ndarray:
        if isinstance(X, pd.DataFrame):
            if fitting:
                self.channels_ = [str(c) for c in X.columns]
            else:
                missing = [c for c in self.channels_ if c not in X.columns]
                if missing:
                    raise KeyError(f"SDAE input lacks channels {missing}")
                X = X[self.channels_]
            X = X.to_numpy(dtype=float)
        else:
            X = np.asarray(X, dtype=float)
            if fitting:
                X2 = X if X.ndim == 2 else X.reshape(len(X), -1)
                self.channels_ = [f"x{i}" for i in range(X2.shape[1])]
        if X.ndim != 2:
            raise ValueError(f"expected a 2-D array (rows × channels), got shape {X.shape}")
        if not fitting and X.shape[1] != len(self.channels_):
            raise ValueError(f"expected {len(self.channels_)} channels, got {X.shape[1]}")
        if not np.all(np.isfinite(X)):
            raise ValueError("SDAE input holds NaN or infinite values; drop or fill them first")
        return X

    def _standardise(self, X: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(((X - self.mean_) / self.scale_).astype(np.float32))

    def _check_fitted(self):
        if not hasattr(self, "model_"):
            raise RuntimeError("SDAE is not fitted; call fit() or SDAE.load()")

    # ---- training --------------------------------------------------------------
    def _corrupt(self, h: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        """h̃ = m ⊙ (h + ε): additive Gaussian noise, then masking noise."""
        if self.noise_std > 0:
            h = h + self.noise_std * torch.randn(h.shape, generator=gen)
        if self.mask_fraction > 0:
            keep = torch.rand(h.shape, generator=gen) >= self.mask_fraction
            h = h * keep
        return h

    def _train(self, params, loss_fn, data, epochs, gen, val_fn, phase, log, cosine):
        """Mini-batch Adam on ``loss_fn(batch)``; one history row per epoch."""
        opt = torch.optim.Adam(params, lr=self.lr, weight_decay=self.weight_decay)
        n = data.shape[0]
        bs = max(1, min(self.batch_size, n))
        steps = epochs * math.ceil(n / bs)
        sched = torch.optim.lr_scheduler.LambdaLR(
            opt,
            (lambda s: 0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * s / steps)))
            if cosine
            else (lambda s: 1.0),
        )
        every = max(1, epochs // 10)
        for epoch in range(1, epochs + 1):
            perm = torch.randperm(n, generator=gen)
            total = 0.0
            for start in range(0, n, bs):
                batch = data[perm[start : start + bs]]
                loss = loss_fn(batch)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                sched.step()
                total += loss.item() * batch.shape[0]
            train_loss = total / n
            val_loss = val_fn()
            self.history_.append(
                {"phase": phase, "epoch": epoch, "train_loss": train_loss, "val_loss": val_loss}
            )
            if log is not None and (epoch % every == 0 or epoch == epochs or epoch == 1):
                log(
                    f"sdae {phase} epoch {epoch}/{epochs}: "
                    f"train_loss {train_loss:.5f} val_loss {val_loss:.5f}"
                )

    def fit(self, X, X_val=None, log: Callable[[str], None] | None = None) -> SDAE:
        """Standardise with ``X``'s statistics, pre-train greedily, fine-tune.

        ``X_val`` (same channels) is only monitored: its clean reconstruction
        loss goes into ``history_`` and nothing is chosen by it.
        """
        X = self._as_array(X, fitting=True)
        if X.shape[0] < 2:
            raise ValueError("SDAE.fit needs at least 2 rows")
        self.n_features_in_ = X.shape[1]
        self.mean_ = X.mean(axis=0)
        std = X.std(axis=0)
        self.scale_ = np.where(std > 0, std, 1.0)  # a constant channel passes unscaled
        x = self._standardise(X)
        xv = None if X_val is None else self._standardise(self._as_array(X_val))
        self.history_ = []
        t0 = time.perf_counter()
        with torch_session(self.seed, self.threads):
            gen = torch.Generator().manual_seed(self.seed)
            model = _Stack(self.n_features_in_, self.hidden, self.code_dim)
            L = model.depth

            # 1. greedy layer-wise pre-training: encoder layer k with its mirror decoder L-1-k
            for layer in range(L if self.pretrain_epochs > 0 else 0):
                with torch.no_grad():
                    h = model.encode(x, upto=layer)  # clean code of the layers below
                    hv = None if xv is None else model.encode(xv, upto=layer)
                j = L - 1 - layer

                def layer_loss(hb, layer=layer, j=j):
                    return torch.mean(
                        (model.dec_layer(j, model.enc_layer(layer, self._corrupt(hb, gen))) - hb) ** 2
                    )

                def layer_val(hv=hv, layer=layer, j=j):
                    if hv is None:
                        return float("nan")
                    with torch.no_grad():
                        return float(torch.mean((model.dec_layer(j, model.enc_layer(layer, hv)) - hv) ** 2))

                params = [*model.encoder[layer].parameters(), *model.decoder[j].parameters()]
                self._train(
                    params,
                    layer_loss,
                    h,
                    self.pretrain_epochs,
                    gen,
                    layer_val,
                    f"pretrain{layer}",
                    log,
                    cosine=False,
                )

            # 2. fine-tuning of the whole stack: corrupted x → clean x
            def stack_loss(xb):
                return torch.mean((model(self._corrupt(xb, gen)) - xb) ** 2)

            def stack_val():
                if xv is None:
                    return float("nan")
                with torch.no_grad():
                    return float(torch.mean((model(xv) - xv) ** 2))

            self._train(
                list(model.parameters()),
                stack_loss,
                x,
                self.finetune_epochs,
                gen,
                stack_val,
                "finetune",
                log,
                cosine=True,
            )
        self.model_ = model.eval()
        self.fit_seconds_ = time.perf_counter() - t0
        return self

    # ---- inference -------------------------------------------------------------
    def encode(self, X) -> np.ndarray:
        """Codes (n × code_dim) of physical-unit rows (array or DataFrame)."""
        self._check_fitted()
        x = self._standardise(self._as_array(X))
        with torch.inference_mode():
            return self.model_.encode(x).double().numpy()

    def decode(self, codes) -> np.ndarray:
        """Physical-unit channels (m × k) from codes (m × code_dim, or one code)."""
        self._check_fitted()
        c = np.asarray(codes, dtype=np.float32)
        single = c.ndim == 1
        c = np.atleast_2d(c)
        if c.shape[1] != self.code_dim:
            raise ValueError(f"expected codes with {self.code_dim} elements, got shape {c.shape}")
        with torch.inference_mode():
            z = self.model_.decode(torch.from_numpy(c)).double().numpy()
        out = z * self.scale_ + self.mean_
        return out[0] if single else out

    def reconstruct(self, X) -> np.ndarray:
        """decode(encode(X)) in physical units."""
        return self.decode(self.encode(X))

    def transform(self, X) -> np.ndarray:  # scikit-learn name
        return self.encode(X)

    def inverse_transform(self, codes) -> np.ndarray:  # scikit-learn name
        return self.decode(codes)

    # ---- persistence -----------------------------------------------------------
    def to_dict(self) -> dict:
        """Everything the model is, as tensors and plain python containers."""
        self._check_fitted()
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "params": self.get_params(),
            "channels": list(self.channels_),
            "mean": torch.from_numpy(np.asarray(self.mean_, dtype=np.float64).copy()),
            "std": torch.from_numpy(np.asarray(self.scale_, dtype=np.float64).copy()),
            "state_dict": {k: v.detach().clone() for k, v in self.model_.state_dict().items()},
            "history": [dict(r) for r in getattr(self, "history_", [])],
        }

    def save(self, path) -> Path:
        """Write a ``torch.load(..., weights_only=True)``-safe file (temp + rename)."""
        with atomic_path(path) as tmp:
            torch.save(self.to_dict(), tmp)
        return Path(path)

    @classmethod
    def from_dict(cls, d: dict) -> SDAE:
        if d.get("format") != FORMAT:
            raise ValueError(f"not an SDAE file (format {d.get('format')!r})")
        self = cls(**d["params"])
        self.channels_ = list(d["channels"])
        self.n_features_in_ = len(self.channels_)
        self.mean_ = d["mean"].numpy().astype(float)
        self.scale_ = d["std"].numpy().astype(float)
        model = _Stack(self.n_features_in_, self.hidden, self.code_dim)
        model.load_state_dict(d["state_dict"])
        self.model_ = model.eval()
        self.history_ = list(d.get("history", []))
        return self

    @classmethod
    def load(cls, path) -> SDAE:
        return cls.from_dict(torch.load(path, map_location="cpu", weights_only=True))


def encode(model: SDAE, X) -> np.ndarray:
    """Module-level ``model.encode(X)``."""
    return model.encode(X)


def decode(model: SDAE, codes) -> np.ndarray:
    """Module-level ``model.decode(codes)``."""
    return model.decode(codes)


# --------------------------------------------------------------------------- #
# the stage
# --------------------------------------------------------------------------- #
def _units(channels: Sequence[str], table: Path | None) -> dict[str, str]:
    """Units from the channel table ingest writes beside the clean logs (the one source of units)."""
    units: dict[str, str] = {}
    if table is not None and Path(table).exists():
        try:
            t = pd.read_csv(table)
            if {"name", "unit"} <= set(t.columns):
                units = {str(n): str(u) for n, u in zip(t["name"], t["unit"]) if isinstance(u, str) and u}
        except Exception:  # a figure label is not worth failing the stage for
            units = {}
    return {c: units.get(c, "") for c in channels}


def _plot_reconstruction(path, time_min, actual, sdae, pca, channels, why, units, r2, title, code_dim):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(channels), 1, figsize=(10, 2.3 * len(channels)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, i in zip(axes, range(len(channels))):
        ax.plot(time_min, actual[:, i], color="0.25", lw=0.8, label="actual (held out)")
        ax.plot(time_min, sdae[:, i], color="C0", lw=1.2, label="SDAE reconstruction")
        ax.plot(time_min, pca[:, i], color="C1", lw=0.9, ls="--", label=f"PCA-{code_dim} reconstruction")
        unit = units.get(channels[i], "")
        ax.set_ylabel(f"{channels[i]}\n[{unit}]" if unit else channels[i], fontsize=8)
        ax.set_title(
            f"{channels[i]} ({why[i]}): held-out R² SDAE {r2['sdae'][i]:.3f}, "
            f"PCA-{code_dim} {r2['pca'][i]:.3f}",
            fontsize=9,
        )
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.965), ncol=3, fontsize=8, frameon=False
    )
    axes[-1].set_xlabel("time since start of the shown held-out window [min]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    save_figure(path, fig, dpi=110)


def _channels_to_show(channels, target, z_train, r2_test, k=3):
    """(channel, why) for the figure: the target, the worst-reconstructed other channel,
    then the other channels least correlated with the target (what the target does not show)."""
    shown = [(target, "target")] if target in channels else []
    rest = [i for i, c in enumerate(channels) if c != target]
    if not rest:
        return shown
    worst = min(rest, key=lambda i: r2_test[i])
    shown.append((channels[worst], "worst reconstructed"))
    rest.remove(worst)
    if target in channels:
        t = z_train[:, channels.index(target)]
        corr = {
            i: abs(np.corrcoef(t, z_train[:, i])[0, 1]) if np.std(z_train[:, i]) > 0 else 0.0 for i in rest
        }
        rest.sort(key=lambda i: corr[i])
    return shown + [(channels[i], "least correlated with the target") for i in rest[: k - 1]]


def _resegment(segment: pd.Series, kept: np.ndarray) -> pd.Series:
    """Segment ids after dropping rows: a dropped row ends a segment (runs stay gap-free)."""
    seg = segment.to_numpy()
    pos = np.flatnonzero(kept)
    new_run = np.ones(len(pos), dtype=bool)
    new_run[1:] = (np.diff(pos) > 1) | (seg[pos][1:] != seg[pos][:-1])
    return pd.Series(np.cumsum(new_run) - 1, index=segment.index[pos], dtype="int64")


def run_sdae(
    clean_logs,
    selected_json,
    outdir,
    params: dict | None = None,
    seed: int = 0,
    threads: int = 1,
    train_fraction: float = 0.8,
    log: Callable[[str], None] = print,
    channels_csv=None,
) -> dict:
    """Stage ``sdae``: fit on the first ``train_fraction`` of rows, score the rest.

    Writes ``model.pt``, ``codes.parquet``, ``metrics.json``, ``curve.csv`` and
    ``reconstruction.png`` under ``outdir`` and returns what the CLI logs to
    MLflow: ``{"metrics", "params", "artifacts", "curves"}``. ``channels_csv``
    (default: ``channels.csv`` beside the logs, if any) only supplies units for
    the figure.

    Rows with NaN/inf in an input channel or the action are dropped (and
    logged); a segment is split where rows were dropped, so each ``segment`` in
    ``codes.parquet`` stays a gap-free run. The held-out rows are passed to
    ``SDAE.fit`` only as the monitored ``val_loss`` of ``curve.csv``; no choice
    is made on them.
    """
    t_start = time.perf_counter()
    params = dict(params or {})
    unknown = sorted(set(params) - set(HYPER_PARAMETERS))
    if unknown:
        raise KeyError(f"unknown SDAE parameters {unknown}; known: {list(HYPER_PARAMETERS)}")
    if not 0 < train_fraction < 1:
        raise ValueError(f"train_fraction must lie in (0, 1), got {train_fraction}")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(max(1, int(threads)))

    selected = read_json(selected_json)
    target, action = selected["target"], selected["action"]
    channels = [c for c in selected["channels"] if c != action]
    if len(channels) < len(selected["channels"]):
        log(f"sdae: the action channel {action!r} was listed among the channels; it is not an input")
    if target not in channels:
        log(f"sdae: warning: the target {target!r} is not among the selected channels")

    logs = pd.read_parquet(clean_logs)
    missing = [c for c in ["timestamp", "segment", action, *channels] if c not in logs.columns]
    if missing:
        raise KeyError(f"{clean_logs}: missing columns {missing}")
    if not logs["timestamp"].is_monotonic_increasing:
        log("sdae: logs not in time order; sorting by timestamp")
        logs = logs.sort_values("timestamp", kind="stable")
    logs = logs.reset_index(drop=True)
    kept = np.isfinite(logs[[*channels, action]].to_numpy(dtype=float)).all(axis=1)
    n_dropped = int((~kept).sum())
    segment = logs["segment"].astype("int64")
    if n_dropped:
        log(
            f"sdae: dropping {n_dropped} of {len(logs)} rows with NaN/inf in the inputs or the action; "
            "segments split there"
        )
        segment = _resegment(segment, kept)
        logs = logs.loc[kept].reset_index(drop=True)
        segment = segment.reset_index(drop=True)
    n = len(logs)
    n_train = int(n * train_fraction)
    if n_train < 2 or n - n_train < 2:
        raise ValueError(f"too few rows ({n}) for a {train_fraction:.0%} chronological split")
    X = logs[channels].to_numpy(dtype=float)
    X_train, X_test = X[:n_train], X[n_train:]
    log(
        f"sdae: {n} rows ({n_train} train, {n - n_train} held out), {len(channels)} channels, target {target}"
    )

    model = SDAE(**params, seed=seed, threads=threads)
    model.fit(pd.DataFrame(X_train, columns=channels), X_val=X_test, log=log)
    log(f"sdae: fitted in {model.fit_seconds_:.1f} s")

    # reconstruction: SDAE and its linear floor, PCA to code_dim components
    from sklearn.decomposition import PCA

    codes = model.encode(X)
    rec = model.decode(codes)
    mean, scale = model.mean_, model.scale_
    Z = (X - mean) / scale
    pca = PCA(n_components=min(model.code_dim, len(channels)), svd_solver="full", random_state=seed)
    pca.fit(Z[:n_train])
    rec_pca = pca.inverse_transform(pca.transform(Z)) * scale + mean

    def block(sl, r):
        m = regression_metrics(Z[sl], (r[sl] - mean) / scale)  # standardised: channels weigh equally
        pc = per_column(X[sl], r[sl])
        m["physical"] = {c: {k: float(pc[k][i]) for k in METRIC_NAMES} for i, c in enumerate(channels)}
        return m

    test, train = slice(n_train, None), slice(0, n_train)
    sd_test, sd_train = block(test, rec), block(train, rec)
    pca_test, pca_train = block(test, rec_pca), block(train, rec_pca)
    std_only = {k: sd_test[k] for k in METRIC_NAMES}
    metrics_json = {
        **std_only,
        "standardized": std_only,
        "physical": sd_test["physical"],
        "pca": {
            **{k: pca_test[k] for k in METRIC_NAMES},
            "physical": pca_test["physical"],
            "train": {k: pca_train[k] for k in METRIC_NAMES},
            "explained_variance_ratio": float(np.sum(pca.explained_variance_ratio_)),
        },
        "train": {k: sd_train[k] for k in METRIC_NAMES},
        "target": target,
        "action": action,
        "channels": channels,
        "n_train": n_train,
        "n_test": n - n_train,
        "n_channels": len(channels),
        "code_dim": model.code_dim,
        "n_dropped_nan": n_dropped,
        "fit_seconds": model.fit_seconds_,
        "params": model.get_params(),
    }

    # files
    model_path = model.save(outdir / "model.pt")
    codes_df = pd.DataFrame(
        {
            "timestamp": logs["timestamp"].to_numpy(),
            "segment": segment.to_numpy(dtype="int64"),
            "split": np.where(np.arange(n) < n_train, "train", "test"),
        }
    )
    for i in range(model.code_dim):
        codes_df[f"code_{i}"] = codes[:, i]
    codes_df[action] = logs[action].to_numpy(dtype=float)
    codes_path, metrics_path = outdir / "codes.parquet", outdir / "metrics.json"
    curve_path = outdir / "curve.csv"
    write_parquet(codes_path, codes_df)
    write_json(metrics_path, metrics_json)
    curve = pd.DataFrame(model.history_, columns=["phase", "epoch", "train_loss", "val_loss"])
    write_csv(curve_path, curve)

    shown_why = _channels_to_show(
        channels, target, Z[:n_train], [sd_test["physical"][c]["r2"] for c in channels]
    )
    shown, why = [c for c, _ in shown_why], [w for _, w in shown_why]
    idx = [channels.index(c) for c in shown]
    w = slice(n_train, min(n, n_train + 1800))  # the first 30 min (at 1 Hz) of the held-out part
    ts = logs["timestamp"].iloc[w]
    if np.issubdtype(ts.dtype, np.datetime64):
        tmin = (ts - ts.iloc[0]).dt.total_seconds().to_numpy() / 60.0
        start = str(ts.iloc[0])
    else:
        tmin = np.arange(len(ts)) / 60.0
        start = f"row {n_train}"
    fig_path = outdir / "reconstruction.png"
    _plot_reconstruction(
        fig_path,
        tmin,
        X[w][:, idx],
        rec[w][:, idx],
        rec_pca[w][:, idx],
        shown,
        why,
        _units(shown, Path(channels_csv) if channels_csv else Path(clean_logs).with_name("channels.csv")),
        {
            "sdae": [sd_test["physical"][c]["r2"] for c in shown],
            "pca": [pca_test["physical"][c]["r2"] for c in shown],
        },
        f"SDAE ({len(channels)} channels → {model.code_dim} codes) on held-out data from {start}; "
        f"mean R² SDAE {sd_test['r2']:.3f}, PCA-{model.code_dim} {pca_test['r2']:.3f}",
        model.code_dim,
    )

    flat = {k: sd_test[k] for k in METRIC_NAMES}
    flat.update({f"pca_{k}": pca_test[k] for k in METRIC_NAMES})
    flat.update({f"train_{k}": sd_train[k] for k in METRIC_NAMES})
    flat.update({f"pca_train_{k}": pca_train[k] for k in METRIC_NAMES})
    if target in channels:
        flat.update({f"target_{k}": sd_test["physical"][target][k] for k in METRIC_NAMES})
        flat.update({f"pca_target_{k}": pca_test["physical"][target][k] for k in METRIC_NAMES})
    r2s = [sd_test["physical"][c]["r2"] for c in channels]
    flat["r2_min_channel"] = float(min(r2s))
    flat.update({f"r2_{c}": sd_test["physical"][c]["r2"] for c in channels})
    flat.update(
        n_train=float(n_train),
        n_test=float(n - n_train),
        n_channels=float(len(channels)),
        code_dim=float(model.code_dim),
        n_dropped_nan=float(n_dropped),
        fit_seconds=float(model.fit_seconds_),
    )
    curves = {}
    for phase in dict.fromkeys(r["phase"] for r in model.history_):
        rows = [r for r in model.history_ if r["phase"] == phase]
        curves[f"sdae_{phase}_train_loss"] = [r["train_loss"] for r in rows]
        curves[f"sdae_{phase}_val_loss"] = [r["val_loss"] for r in rows]
    log(
        f"sdae: held-out R² {sd_test['r2']:.4f} EVS {sd_test['evs']:.4f} "
        f"(PCA-{model.code_dim}: R² {pca_test['r2']:.4f} EVS {pca_test['evs']:.4f}); "
        f"worst channel R² {min(r2s):.3f}; {time.perf_counter() - t_start:.1f} s in all"
    )
    return {
        "metrics": flat,
        "params": {**model.get_params(), "train_fraction": train_fraction, "n_channels": len(channels)},
        "artifacts": [str(p) for p in (model_path, codes_path, metrics_path, curve_path, fig_path)],
        "curves": curves,
    }
