"""LWPR: each experience's Q_i(q) as one LWPR model over the relative query q - x_i (6 inputs,
in the memory's -1..1 units), predicting Q and starting from C (the model's default where no
trusted receptive field covers the query). A model is made on its experience's first update.

Eq. 5 moves the model toward Q + alpha (target - Q) at the query, Q its prediction there.
"""

from __future__ import annotations

import numpy as np

from ..lwpr import LWPR
from ..lwpr_batch import ModelDivergedError, predict_models, update_models
from ..lwpr_config import LWPRConfig
from .config import LwprQConfig

_SEEN_LIMIT = 4096  # recent predictions remembered (a decision asks about a dozen)


class LwprQ:
    def __init__(self, c: float, config: LwprQConfig | None = None) -> None:
        self.c = float(c)
        self.config = config or LwprQConfig()
        cfg = self.config
        # Q is learned in units of C (norm_out), so the fields' numbers stay near 1.
        self._model_config = LWPRConfig(init_D=cfg.init_d, init_alpha=cfg.init_alpha, w_gen=cfg.w_gen,
                                        trust_after=cfg.trust_after, norm_out=self.c, default=self.c)
        self.models: dict[int, LWPR] = {}
        # (experience, relative query bytes) -> (model, its n_updates then, Q): recent predictions
        self._seen: dict[tuple[int, bytes], tuple[LWPR, int, float]] = {}

    def values(self, relative: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        return self._values(relative, candidates, recall=False)

    def _values(self, relative: np.ndarray, candidates: np.ndarray, recall: bool) -> np.ndarray:
        """Q of each candidate. A prediction depends only on the model and the input, so one asked
        before of a model not updated since is taken from `_seen` when `recall` (the update asks
        again for the Q its decision computed): the same number, without the work."""
        out = np.full(len(candidates), self.c)
        ask, keys = [], []
        seen = self._seen
        for j, i in enumerate(candidates):
            model = self.models.get(int(i))
            if model is None:
                continue
            key = (int(i), relative[j].tobytes())
            if recall:
                hit = seen.get(key)
                if hit is not None and hit[0] is model and hit[1] == model.n_updates:
                    out[j] = hit[2]
                    continue
            ask.append(j)
            keys.append((key, model))
        if ask:  # one pass over every model asked (LWPR.predict's numbers to round-off)
            got = predict_models([m for _, m in keys], relative[ask])
            out[ask] = got
            if len(seen) > _SEEN_LIMIT:
                seen.clear()
            for (key, model), value in zip(keys, got.tolist()):
                seen[key] = (model, model.n_updates, value)
        return out

    def update(self, relative: np.ndarray, candidates: np.ndarray, targets: np.ndarray, alpha: float) -> None:
        current = self._values(relative, candidates, recall=True)
        models = []
        for i in candidates:
            model = self.models.get(int(i))
            if model is None:
                model = self.models[int(i)] = LWPR(6, 1, self._model_config)
            models.append(model)
        try:  # all of them in one pass: the numbers of updating them one by one
            update_models(models, relative, current + alpha * (np.asarray(targets, dtype=float) - current))
        except ModelDivergedError as exc:
            from .learner import PracticeError

            raise PracticeError(f"the LWPR model of experience {int(candidates[exc.model])} diverged: {exc}") from None

    def learned(self) -> np.ndarray:
        return np.array(sorted(self.models), dtype=np.int64)

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        order = sorted(self.models)
        return ({"experiences": np.array(order, dtype=np.int64)},
                {"kind": "lwpr", "c": self.c, "config": self.config.model_dump(mode="json"),
                 "models": [self.models[i].to_dict() for i in order]})

    @classmethod
    def load(cls, arrays: dict[str, np.ndarray], meta: dict) -> LwprQ:
        q = cls(meta["c"], LwprQConfig.model_validate(meta["config"]))
        order = [int(i) for i in arrays["experiences"]]
        if len(order) != len(meta["models"]):
            raise ValueError("an LWPR Q checkpoint needs one model per listed experience")
        q.models = {i: LWPR.from_dict(m) for i, m in zip(order, meta["models"])}
        return q
