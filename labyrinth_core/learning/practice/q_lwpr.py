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

from ..lwpr import LWPR
from ..lwpr_batch import ModelDivergedError, predict_models, update_models
from ..lwpr_config import LWPRConfig
from .config import LwprQConfig

_RECENT = 3  # calls of `values` remembered: the update of a primitive comes one decision after its own


class LwprQ:
    def __init__(self, c: float, config: LwprQConfig | None = None) -> None:
        self.c = float(c)
        self.config = config or LwprQConfig()
        cfg = self.config
        # Q is learned in units of C (norm_out), so the fields' numbers stay near 1.
        self._model_config = LWPRConfig(init_D=cfg.init_d, init_alpha=cfg.init_alpha, w_gen=cfg.w_gen,
                                        trust_after=cfg.trust_after, norm_out=self.c, default=self.c)
        self.models: dict[int, LWPR] = {}
        # per experience: the least and greatest value its model was trained toward, C included
        self.bounds: dict[int, tuple[float, float]] = {}
        # the last calls of `values` that asked models, for `_recall`: ({experience: its position in the
        # call}, the models asked, their n_updates then, the relative queries, Q)
        self._recent: list[tuple[dict[int, int], list[LWPR], list[int], np.ndarray, list[float]]] = []

    def values(self, relative: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        out = np.full(len(candidates), self.c)
        ids = candidates.tolist() if isinstance(candidates, np.ndarray) else [int(i) for i in candidates]
        models = self.models
        have = [j for j, i in enumerate(ids) if i in models]
        if have:  # one pass over every model asked (exactly LWPR.predict's numbers)
            asked = [models[ids[j]] for j in have]
            rows = relative[have]
            q = predict_models(asked, rows)
            bounds, c = self.bounds, (self.c, self.c)  # a model not trained yet (an update that diverged) predicts C
            lo, hi = np.array([bounds.get(ids[j], c) for j in have]).T
            np.minimum(np.maximum(q, lo, out=q), hi, out=q)  # np.clip, without its wrapper's cost
            out[have] = q
            self._recent.append(({ids[j]: k for k, j in enumerate(have)}, asked, [m.n_updates for m in asked], rows,
                                 q.tolist()))
            del self._recent[:-_RECENT]
        return out

    def _recall(self, relative: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        """`values`, taking a Q a recent call computed for the same model at the same input when the model
        has not been updated since: a prediction depends only on the model and its input, so it is the
        same number (the update asks again for the Q its decision computed)."""
        out = np.full(len(candidates), self.c)
        ask = []
        models = self.models
        for j, i in enumerate(candidates.tolist()):
            model = models.get(i)
            if model is None:
                continue
            row = relative[j].tobytes()  # the same bits: an equal -0.0 and 0.0 are not the same input
            for where, asked, versions, rows, q in reversed(self._recent):
                k = where.get(i)
                if k is not None and asked[k] is model and versions[k] == model.n_updates and rows[k].tobytes() == row:
                    out[j] = q[k]
                    break
            else:
                ask.append(j)
        if ask:
            out[ask] = self.values(relative[ask], candidates[ask])
        return out

    def update(self, relative: np.ndarray, candidates: np.ndarray, targets: np.ndarray, alpha: float) -> None:
        current = self._recall(relative, np.asarray(candidates, dtype=np.int64))
        models = []
        for i in candidates:
            model = self.models.get(int(i))
            if model is None:
                model = self.models[int(i)] = LWPR(6, 1, self._model_config)
            models.append(model)
        trained_toward = current + alpha * (np.asarray(targets, dtype=float) - current)
        try:  # all of them in one pass: the numbers of updating them one by one
            update_models(models, relative, trained_toward)
        except ModelDivergedError as exc:
            from .learner import PracticeError

            raise PracticeError(f"the LWPR model of experience {int(candidates[exc.model])} diverged: {exc}") from None
        c = self.c
        for i, y in zip(np.asarray(candidates, dtype=np.int64).tolist(), trained_toward.tolist()):
            lo, hi = self.bounds.get(i, (c, c))
            self.bounds[i] = (min(lo, y), max(hi, y))

    def learned(self) -> np.ndarray:
        return np.array(sorted(self.models), dtype=np.int64)

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        order = sorted(self.models)
        bounds = np.array([self.bounds.get(i, (self.c, self.c)) for i in order], dtype=np.float64).reshape(-1, 2)
        return ({"experiences": np.array(order, dtype=np.int64), "bounds": bounds},
                {"kind": "lwpr", "c": self.c, "config": self.config.model_dump(mode="json"),
                 "models": [self.models[i].to_dict() for i in order]})

    @classmethod
    def load(cls, arrays: dict[str, np.ndarray], meta: dict) -> LwprQ:
        q = cls(meta["c"], LwprQConfig.model_validate(meta["config"]))
        order = [int(i) for i in arrays["experiences"]]
        if len(order) != len(meta["models"]):
            raise ValueError("an LWPR Q checkpoint needs one model per listed experience")
        q.models = {i: LWPR.from_dict(m) for i, m in zip(order, meta["models"])}
        # checkpoints from before the bounds were kept: unbounded, as they were saved
        bounds = arrays.get("bounds", np.tile([-np.inf, np.inf], (len(order), 1)))
        if bounds.shape != (len(order), 2) or np.isnan(bounds).any() or (bounds[:, 0] > bounds[:, 1]).any():
            raise ValueError("an LWPR Q checkpoint needs a (least, greatest) pair per listed experience")
        q.bounds = {i: (float(lo), float(hi)) for i, (lo, hi) in zip(order, bounds.tolist())}
        return q
