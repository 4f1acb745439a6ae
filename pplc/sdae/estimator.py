"""Stacked denoising autoencoder (SDAE): feature extraction of source §3.1.2, Table 1.

The screened state channels (slurry concentration and the channels related to
it; never the swing-speed action) are compressed into a ``code_dim``-element
feature vector, the *code* of the row (this estimator's default and the source
study's: 7 elements; the workflow's ``sdae.code_dim``: 14), that the dynamics
model and the agents work in.

Architecture (``hidden=(64, 32)``, ``code_dim=7``, k input channels)::

    encoder  k ─tanh→ 64 ─tanh→ 32 ─linear→ 7      (the code)
    decoder  7 ─tanh→ 32 ─tanh→ 64 ─linear→ k

tanh keeps every hidden unit bounded and smooth (the decoder is later driven
by codes that a learned model predicts, so a smooth, bounded decoder is the
safer choice); the code layer and the output layer are linear, so the code is
not squashed and the output can reach any standardised value.

The denoising autoencoder of source §3.1.2, eq. 5-8, one layer pair at a
time (the order in which a denoising autoencoder is defined: corruption,
encoding, decoding, loss):

- eq. 5, corruption ``h̃ = m ⊙ (h + ε)``, ``ε ~ N(0, noise_std²)``,
  ``m ~ Bernoulli(1 − mask_fraction)`` (:meth:`SDAE._corrupt`);
- eq. 6, encoding ``y = tanh(W h̃ + b)`` (linear for the code layer);
- eq. 7, decoding ``z = tanh(W' y + b')`` (linear for the output layer);
- eq. 8, the reconstruction loss ``L = ‖z − h‖²`` against the *clean* input;
  optionally weighted, ``L = Σ_rows s_n Σ_channels c_k (z_nk − h_nk)² / (Σ s_n · Σ c_k)``,
  with channel weights ``c`` (``channel_weights``: the channels the reward reads
  weigh more) and row weights ``s`` (``fit(..., sample_weight=...)``: rows near
  the safety limits weigh more). All ones is the source's plain loss.

*Explicit channels* (``explicit``, beyond the source; none by default): named
input channels carried beside the code unchanged, in standardised units. The
code the dynamics model and the agents see is then ``code_dim + len(explicit)``
elements long, ``[learned code, x_explicit]``; ``decode`` reads those channels from the
extra elements instead of the decoder, and eq. 8 leaves them out (they need
no reconstruction), so the learned code spends itself on the other channels.
With the target and the reward's safety channels explicit, the reward sees the
safety limits with no decoder smoothing their peaks away.

*The line memory* (``line_memory_``, a :class:`~pplc.line_memory.LineMemory`
the stage sets; ``None`` by default, as in the source): the learned world's
state is then ``[code, m]``, ``n_state = n_codes + 1`` long. ``m`` is a
trailing mean over rows, not a function of one row, so ``encode`` does not
give it; ``decode`` takes a code or a state and leaves ``m`` out.

Training, with ``x`` the channels standardised by the training rows' mean and
standard deviation, and ``h₀ = x``:

1. *Greedy layer-wise pre-training.* For layer ``l`` (encoder layer ``l`` with
   its mirror decoder layer) the input is the clean output ``h_l`` of the
   already trained layers below; it is corrupted (eq. 5; masking noise sets an
   entry to 0, the training mean) and the pair is trained to reconstruct the
   clean input: ``min ‖dec_l(enc_l(h̃_l)) − h_l‖²`` (eq. 6-8).
2. *Fine-tuning.* The whole stack is trained end to end on the same corruption
   of ``x``: ``min ‖dec(enc(x̃)) − x‖²``, Adam, cosine-decayed learning rate.

Losses are mean squared errors in standardised units, so every channel weighs
the same unless ``channel_weights`` says otherwise (the weights reach the layers
that output channels: the first pre-trained pair and the fine-tuning). Nothing
is selected on held-out data: ``fit(X, X_val)`` only
*reports* the clean reconstruction loss on ``X_val`` per epoch (the curve).

Table 1 reports MAE, RMSE, R² and EVS (eq. 25-28, ``pplc.metrics``) of the
reconstruction on held-out data; the stage (:mod:`pplc.sdae.stage`) adds the
same metrics for PCA to ``code_dim`` components, the linear floor the SDAE has
to beat.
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

from pplc.io import atomic_path
from pplc.line_memory import LineMemory
from pplc.seeding import torch_session

FORMAT = "pplc.sdae"
FORMAT_VERSION = 1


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
    def enc_layer(self, k: int, h: torch.Tensor) -> torch.Tensor:  # eq. 6
        z = self.encoder[k](h)
        return z if k == self.depth - 1 else torch.tanh(z)

    def dec_layer(self, j: int, h: torch.Tensor) -> torch.Tensor:  # eq. 7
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


def _weighted_mse(z: torch.Tensor, h: torch.Tensor, row_w, col_w) -> torch.Tensor:
    """Eq. 8 as a mean over the batch: plain, or with row and channel weights (each of mean 1 overall)."""
    err = (z - h) ** 2
    if row_w is None and col_w is None:
        return torch.mean(err)  # the source's loss, in the order it always summed
    per_row = (err * col_w).mean(1) if col_w is not None else err.mean(1)
    return per_row.mean() if row_w is None else (per_row * row_w).sum() / row_w.sum()


# --------------------------------------------------------------------------- #
# the estimator
# --------------------------------------------------------------------------- #
class SDAE:
    """Stacked denoising autoencoder on physical-unit channels (scikit-learn style).

    Parameters
    ----------
    hidden : widths of the hidden layers between input and code, outermost first.
    code_dim : elements of the code (the feature vector); 7 in the source study (the workflow: 14).
    noise_std : std of the additive Gaussian corruption, in standardised units.
    mask_fraction : fraction of entries set to 0 (masking noise) in corruption.
    pretrain_epochs : epochs of greedy pre-training per layer (0 skips it).
    finetune_epochs : epochs of end-to-end fine-tuning.
    batch_size, lr, weight_decay : Adam's mini-batch size, step size, L2 penalty.
    channel_weights : one weight per input channel in eq. 8 (``None``: all 1,
        the source's plain loss); normalised to mean 1.
    explicit : names of input channels carried beside the code (see above;
        empty: the source's code); fitting needs a DataFrame that names them.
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
        channel_weights: Sequence[float] | None = None,
        explicit: Sequence[str] = (),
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
        self.channel_weights = None if channel_weights is None else [float(w) for w in channel_weights]
        self.explicit = tuple(str(c) for c in explicit)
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
            "channel_weights": self.channel_weights,
            "explicit": list(self.explicit),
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

    @property
    def n_codes(self) -> int:
        """Elements of the code ``encode`` returns: the learned code's, then the explicit channels."""
        return self.code_dim + len(self.explicit)

    @property
    def n_state(self) -> int:
        """Elements of the learned world's state: the code's, and the line memory where the stage set one."""
        return self.n_codes + (getattr(self, "line_memory_", None) is not None)

    def _explicit_index(self) -> list[int]:
        missing = [c for c in self.explicit if c not in self.channels_]
        if missing:
            raise ValueError(f"explicit channels {missing} are not among the SDAE's inputs")
        return [self.channels_.index(c) for c in self.explicit]

    def _check_fitted(self):
        if not hasattr(self, "model_"):
            raise RuntimeError("SDAE is not fitted; call fit() or SDAE.load()")

    # ---- training --------------------------------------------------------------
    def _corrupt(self, h: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        """Eq. 5, h̃ = m ⊙ (h + ε): additive Gaussian noise, then masking noise."""
        if self.noise_std > 0:
            h = h + self.noise_std * torch.randn(h.shape, generator=gen)
        if self.mask_fraction > 0:
            keep = torch.rand(h.shape, generator=gen) >= self.mask_fraction
            h = h * keep
        return h

    def _train(self, params, loss_fn, data, epochs, gen, val_fn, phase, log, cosine, row_w=None):
        """Mini-batch Adam on ``loss_fn(batch, batch_row_weights)``; one history row per epoch."""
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
                rows = perm[start : start + bs]
                batch = data[rows]
                loss = loss_fn(batch, None if row_w is None else row_w[rows])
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

    def fit(self, X, X_val=None, log: Callable[[str], None] | None = None, sample_weight=None) -> SDAE:
        """Standardise with ``X``'s statistics, pre-train greedily, fine-tune.

        ``X_val`` (same channels) is only monitored: its clean, unweighted
        reconstruction loss goes into ``history_`` and nothing is chosen by it.
        ``sample_weight`` (one non-negative weight per row of ``X``) weighs the
        rows in eq. 8; ``None`` weighs them alike.
        """
        X = self._as_array(X, fitting=True)
        if X.shape[0] < 2:
            raise ValueError("SDAE.fit needs at least 2 rows")
        row_w = None
        if sample_weight is not None:
            sw = np.asarray(sample_weight, dtype=float)
            if sw.shape != (X.shape[0],) or not np.isfinite(sw).all() or (sw < 0).any() or sw.sum() <= 0:
                raise ValueError(f"sample_weight must be {X.shape[0]} finite non-negative weights, not all 0")
            row_w = torch.from_numpy((sw / sw.mean()).astype(np.float32))
        col_w = None
        if self.channel_weights is not None:
            cw = np.asarray(self.channel_weights, dtype=float)
            if cw.shape != (X.shape[1],) or not np.isfinite(cw).all() or (cw < 0).any() or cw.sum() <= 0:
                raise ValueError(f"channel_weights must be {X.shape[1]} finite weights >= 0, not all 0")
            col_w = torch.from_numpy((cw / cw.mean()).astype(np.float32))
        self.explicit_index_ = self._explicit_index()
        if self.explicit_index_:  # carried unchanged: nothing to reconstruct, eq. 8 leaves them out
            cw = np.ones(X.shape[1]) if col_w is None else col_w.numpy().astype(float)
            cw[self.explicit_index_] = 0.0
            if cw.sum() <= 0:
                raise ValueError("every channel is explicit: the SDAE has nothing left to encode")
            col_w = torch.from_numpy((cw / cw.mean()).astype(np.float32))
        self.n_features_in_ = X.shape[1]
        self.mean_ = X.mean(axis=0)
        std = X.std(axis=0)
        self.scale_ = np.where(std > 0, std, 1.0)  # a constant channel passes unscaled
        x = self._standardise(X)
        xv = None if X_val is None else self._standardise(self._as_array(X_val))
        self.history_ = []
        self.line_memory_ = None  # the stage's (the state's line memory), not the fit's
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

                def layer_loss(hb, wb, layer=layer, j=j):  # eq. 8 for one layer pair
                    z = model.dec_layer(j, model.enc_layer(layer, self._corrupt(hb, gen)))
                    return _weighted_mse(z, hb, wb, col_w if layer == 0 else None)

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
                    row_w=row_w,
                )

            # 2. fine-tuning of the whole stack: corrupted x → clean x
            def stack_loss(xb, wb):  # eq. 8 on the whole stack
                return _weighted_mse(model(self._corrupt(xb, gen)), xb, wb, col_w)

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
                row_w=row_w,
            )
        self.model_ = model.eval()
        self.fit_seconds_ = time.perf_counter() - t0
        return self

    # ---- inference -------------------------------------------------------------
    def encode(self, X) -> np.ndarray:
        """Codes (n × n_codes: the learned code, then the explicit channels) of physical-unit rows."""
        self._check_fitted()
        X = self._as_array(X)
        with torch.inference_mode():
            codes = self.model_.encode(self._standardise(X)).double().numpy()
        if not self.explicit_index_:
            return codes
        i = self.explicit_index_  # standardised in float64: decode gives them back to the last digit
        return np.concatenate([codes, (X[:, i] - self.mean_[i]) / self.scale_[i]], axis=1)

    def decode(self, codes) -> np.ndarray:
        """Physical-unit channels (m × k) from codes (m × n_codes, or one code)."""
        self._check_fitted()
        c64 = np.asarray(codes, dtype=np.float64)
        single = c64.ndim == 1
        c64 = np.atleast_2d(c64)
        if c64.shape[1] not in (self.n_codes, self.n_state):
            raise ValueError(f"expected codes with {self.n_codes} elements, got shape {c64.shape}")
        c64 = c64[:, : self.n_codes]  # a state's line memory is not decoded
        c = np.ascontiguousarray(c64[:, : self.code_dim], dtype=np.float32)
        with torch.inference_mode():
            z = self.model_.decode(torch.from_numpy(c)).double().numpy()
        if self.explicit_index_:  # the explicit channels are read, not decoded
            z[:, self.explicit_index_] = c64[:, self.code_dim :]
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
            "line_memory": (lm.to_dict() if (lm := getattr(self, "line_memory_", None)) else None),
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
        self.explicit_index_ = self._explicit_index()
        model = _Stack(self.n_features_in_, self.hidden, self.code_dim)
        model.load_state_dict(d["state_dict"])
        self.model_ = model.eval()
        self.history_ = list(d.get("history", []))
        self.line_memory_ = LineMemory.from_dict(d.get("line_memory"))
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
