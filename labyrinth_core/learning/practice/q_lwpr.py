"""LWPR: each experience's Q_i(q) as one LWPR model over the relative query q - x_i (6 inputs,
in the memory's -1..1 units), predicting Q and starting from C (the model's default where no
trusted receptive field covers the query). A model is made on its experience's first update.

Eq. 5 moves the model toward Q + alpha (target - Q) at the query, Q its prediction there.

A model's prediction is held within the values it was trained toward (C among them). LWPR's local
models are linear in the query, so at a query beyond a field's data the prediction runs on without
bound, and version 2 scaling turns an over-estimate into a nearness: measured on brio-medium, a
model trained at its experience's start predicted Q = 108,000-292,000 (C = 20,000; no reward sums
to that) with the ball in a corner 3.7 cm away, which made that experience ~1,800 times nearer
than any other, and 2 of 30 practised agents chose its Roll To Corner, whose subgoal lay behind the
ball, until each game's no-progress reset. Local tables only ever hold values they were given.
"""

from __future__ import annotations

import numpy as np

from ..lwpr import LWPR, LWPRConfig
from ..lwpr.batch import ModelDivergedError, update_models
from ..lwpr.pool import PredictorPool
from .config import LwprQConfig
from .errors import PracticeError


class LwprQ:
    def __init__(self, c: float, config: LwprQConfig | None = None) -> None:
        self.c = float(c)
        self.config = config or LwprQConfig()
        cfg = self.config
        # Q is learned in units of C (norm_out), so the fields' numbers stay near 1.
        self._model_config = LWPRConfig(
            init_D=cfg.init_d,
            init_alpha=cfg.init_alpha,
            w_gen=cfg.w_gen,
            trust_after=cfg.trust_after,
            norm_out=self.c,
            default=self.c,
        )
        self.models: dict[int, LWPR] = {}
        self._pool = PredictorPool(LWPR(6, 1, self._model_config))  # every model's folded fields, for `values`
        # per experience: the least and greatest value its model was trained toward, C included (C, C for an
        # experience with no model, or one whose first update diverged)
        self._lo, self._hi = np.zeros(0), np.zeros(0)

    @property
    def bounds(self) -> dict[int, tuple[float, float]]:
        return {i: (float(self._lo[i]), float(self._hi[i])) for i in sorted(self.models)}

    def _grow(self, top: int) -> None:
        """Room in the per-experience arrays for experiences below `top`."""
        if top > len(self._lo):
            grow = max(top, 2 * len(self._lo)) - len(self._lo)
            self._lo = np.concatenate([self._lo, np.full(grow, self.c)])
            self._hi = np.concatenate([self._hi, np.full(grow, self.c)])

    def values(self, relative: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        # One compiled pass over every model asked (exactly LWPR.predict's numbers, held within the model's
        # bounds); an experience with no model predicts C, its bounds (C, C) hold it there.
        return self._pool.predict_bounded(
            self.models, np.asarray(candidates, dtype=np.int64), relative, self._lo, self._hi
        )

    def update(
        self,
        relative: np.ndarray,
        candidates: np.ndarray,
        targets: np.ndarray,
        alpha: float,
        current: np.ndarray | None = None,
    ) -> None:
        ids = np.asarray(candidates, dtype=np.int64)
        if current is None:
            current = self.values(relative, ids)
        else:  # the caller's values, asked again only where it does not know them
            current = np.array(current, dtype=float)
            unknown = np.flatnonzero(np.isnan(current))
            if len(unknown):
                current[unknown] = self.values(relative[unknown], ids[unknown])
        keys = ids.tolist()
        models = []
        for i in keys:
            model = self.models.get(i)
            if model is None:
                model = self.models[i] = LWPR(6, 1, self._model_config)
            models.append(model)
        self._grow(max(keys, default=-1) + 1)
        trained_toward = current + alpha * (np.asarray(targets, dtype=float) - current)
        self._pool.changed(keys)
        try:  # all of them in one pass: the numbers of updating them one by one
            update_models(models, relative, trained_toward, validate=False)  # its own models, distinct experiences
        except ModelDivergedError as exc:
            raise PracticeError(f"the LWPR model of experience {keys[exc.model]} diverged: {exc}") from None
        self._pool.refold(self.models, keys)  # now, while they are at hand: most are asked at the next decision
        self._lo[ids] = np.minimum(self._lo[ids], trained_toward)
        self._hi[ids] = np.maximum(self._hi[ids], trained_toward)

    def learned(self) -> np.ndarray:
        return np.array(sorted(self.models), dtype=np.int64)

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        order = sorted(self.models)
        bounds = np.stack([self._lo[order], self._hi[order]], axis=1) if order else np.zeros((0, 2))
        return (
            {"experiences": np.array(order, dtype=np.int64), "bounds": bounds},
            {
                "kind": "lwpr",
                "c": self.c,
                "config": self.config.model_dump(mode="json"),
                "models": [self.models[i].to_dict() for i in order],
            },
        )

    @classmethod
    def load(cls, arrays: dict[str, np.ndarray], meta: dict) -> LwprQ:
        q = cls(meta["c"], LwprQConfig.model_validate(meta["config"]))
        order = [int(i) for i in arrays["experiences"]]
        if len(order) != len(meta["models"]):
            raise ValueError("an LWPR Q checkpoint needs one model per listed experience")
        if len(set(order)) != len(order) or min(order, default=0) < 0:
            raise ValueError("an LWPR Q checkpoint lists each experience once, by a non-negative index")
        q.models = {i: LWPR.from_dict(m) for i, m in zip(order, meta["models"])}
        q._grow(max(order, default=-1) + 1)
        q._pool.changed(order)
        # checkpoints from before the bounds were kept: unbounded, as they were saved
        bounds = arrays.get("bounds", np.tile([-np.inf, np.inf], (len(order), 1)))
        if bounds.shape != (len(order), 2) or np.isnan(bounds).any() or (bounds[:, 0] > bounds[:, 1]).any():
            raise ValueError("an LWPR Q checkpoint needs a (least, greatest) pair per listed experience")
        q._lo[order], q._hi[order] = bounds[:, 0], bounds[:, 1]
        return q
