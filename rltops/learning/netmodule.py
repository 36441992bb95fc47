"""A neural Q-module as the library keeps it: one TOP's network, as named float32 arrays.

The neural engine (:mod:`rltops.exec.neural`) trains its networks as torch tensors; what a
run leaves, and what the next one re-uses, is a :class:`NetModule`: the network's parameters
as numpy arrays by name, and a :class:`~rltops.learning.qmodule.ModuleSignature` whose
``network`` field describes the network's shape and its observation encoder.  A module of a
TOP is one network, saved, versioned and re-used alone, like a table: the library writes it
as one ``safetensors`` file (no pickle: :mod:`rltops.learning.library`).  numpy only, like
the rest of this package: nothing here imports torch.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from rltops.errors import UsageError
from rltops.learning.qmodule import DEFAULT_EPSILON, ModuleSignature

__all__ = ["NetModule"]


class NetModule:
    """One TOP's network: parameters by name (float32), its signature, ε and its learner.

    ``signature.network`` says which network the arrays belong to (layers, sizes, the
    observation encoder); loading arrays of other names or shapes is refused, naming both.
    """

    def __init__(
        self,
        signature: ModuleSignature,
        params: Mapping[str, np.ndarray],
        *,
        epsilon: float = DEFAULT_EPSILON,
    ) -> None:
        if not signature.network:
            raise UsageError(f"Q-module {signature.top}: a network module needs a network")
        self.signature = signature
        self.name = signature.top
        self.params: dict[str, np.ndarray] = {
            k: np.array(v, dtype=np.float32, copy=True) for k, v in params.items()
        }
        self.learner: dict[str, str | float | bool] = {}
        if not 0.0 <= epsilon <= 1.0:
            raise UsageError(f"epsilon must be in [0, 1], not {epsilon}")
        self.epsilon = float(epsilon)

    @property
    def n_states(self) -> int:
        """The signature's rows (1: a network has no table rows)."""
        return self.signature.n_states

    @property
    def n_actions(self) -> int:
        """Actions the network values."""
        return self.signature.n_actions

    def shapes(self) -> dict[str, tuple[int, ...]]:
        """Each parameter's shape, by name: what a loader checks."""
        return {k: tuple(v.shape) for k, v in self.params.items()}

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Copies of the parameters."""
        return {k: v.copy() for k, v in self.params.items()}

    def load_arrays(self, arrays: Mapping[str, np.ndarray]) -> None:
        """Overwrite the parameters with arrays of the same names and shapes (else an error
        naming both sides), every value finite."""
        theirs = {k: tuple(np.shape(v)) for k, v in arrays.items()}
        if theirs != self.shapes():
            raise UsageError(
                f"Q-module {self.name}: parameters {_shapes(theirs)} do not fit its network "
                f"{self.signature.network} ({_shapes(self.shapes())})"
            )
        for k, v in arrays.items():
            value = np.asarray(v, dtype=np.float32)
            if not np.all(np.isfinite(value)):
                raise UsageError(f"Q-module {self.name}: parameter {k} has NaN or infinity")
            self.params[k][...] = value

    def copy(self) -> NetModule:
        """An independent module with the same parameters and signature."""
        other = NetModule(self.signature, self.params, epsilon=self.epsilon)
        other.learner = dict(self.learner)
        return other

    def __repr__(self) -> str:
        return f"NetModule({self.name}: {self.signature.network})"


def _shapes(shapes: Mapping[str, tuple[int, ...]]) -> str:
    return ", ".join(f"{k} {'×'.join(map(str, s)) or 'scalar'}" for k, s in shapes.items())
