"""Prior knowledge during an episode (thesis 5.2): o_p(t) and the overlap reward lambda_o (eq. 5.1)."""

from __future__ import annotations

import numpy as np


class PriorKnowledge:
    """The description matrix O_p (K x T) of one task, read one decision step at a time."""

    def __init__(self, matrix: np.ndarray, alpha_o: float = 4.0) -> None:
        matrix = np.asarray(matrix, dtype=np.float32)
        if matrix.ndim != 2 or matrix.shape[0] == 0:
            raise ValueError(f"the prior matrix must be K x T with K >= 1, got shape {matrix.shape}")
        self.matrix = matrix
        self.alpha_o = float(alpha_o)

    @property
    def num_primitives(self) -> int:
        """K, the length of every o_p(t) vector."""
        return self.matrix.shape[0]

    @property
    def length(self) -> int:
        """T, the number of suggested steps."""
        return self.matrix.shape[1]

    def vector(self, t: int) -> np.ndarray:
        """o_p(t): column t of the matrix at decision step t, the zero vector once the sequence has ended."""
        if t < 0:
            raise ValueError(f"decision step t must be >= 0, got {t}")
        if t >= self.length:
            return np.zeros(self.num_primitives, dtype=np.float32)
        return self.matrix[:, t].copy()

    def shaping(self, x: np.ndarray, t: int) -> float:
        """lambda_o = alpha_o * cos(x, o_p(t)) for a primitive vector x (K,); 0 where o_p(t) = 0.

        x is the executed primitive's one-hot vector (`one_hot`) or the task policy's softmax.
        """
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.num_primitives,):
            raise ValueError(f"the primitive vector must have shape ({self.num_primitives},), got {x.shape}")
        suggestion = self.vector(t).astype(np.float64)
        norms = np.linalg.norm(x) * np.linalg.norm(suggestion)
        if norms == 0.0:
            return 0.0
        return self.alpha_o * float(x @ suggestion) / float(norms)

    def one_hot(self, k: int) -> np.ndarray:
        """The one-hot vector (K,) of primitive index k."""
        if not 0 <= k < self.num_primitives:
            raise ValueError(f"primitive index must be in [0, {self.num_primitives}), got {k}")
        vector = np.zeros(self.num_primitives)
        vector[k] = 1.0
        return vector
