"""The self-recurrent wavelet neural network (SRWNN) of the paper, sections 4.1-4.2.

The network runs in Rust (``slidercrank._native.SRWNN``, the ``no_std`` crate's
``Srwnn<f64, NI, NW>``); this module adds the Python-side conveniences: the named weight
groups, JSON ``save``/``load`` that round-trips exactly, and :func:`train` with a progress bar.

>>> import numpy as np
>>> import slidercrank as sc
>>> net = sc.SRWNN.paper()
>>> net.weights.shape
(16,)
>>> y = net.run(np.zeros((5, 2)))
>>> y_n, g = net.gradient([0.01, -0.02], mode="exact")
>>> g.shape
(16,)
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal, Union, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slidercrank import _native

__all__ = ["GROUPS", "INPUT_SPECS", "SRWNN", "teacher_data", "train"]

#: A slider reference of the closed loop (any of the four reference classes).
ReferenceLike = _native.Sine | _native.PointToPoint | _native.MultiSine | _native.SampledReference
_REFERENCE_TYPES = (
    _native.Sine,
    _native.PointToPoint,
    _native.MultiSine,
    _native.SampledReference,
)

FloatArray = NDArray[np.float64]

#: The weight groups of eq. (27), in the order of the flat vector.
GROUPS: tuple[str, ...] = ("a", "m", "d", "theta", "w")

_FORMAT = "slidercrank.srwnn"
_VERSION = 1

PathLike = Union[str, "os.PathLike[str]"]


class SRWNN:
    """Self-recurrent wavelet neural network with ``n_inputs`` inputs and ``n_wavelons``
    product nodes (``n_inputs * n_wavelons`` self-recurrent wavelets).

    Forward pass (eqs. 18-23): ``u_jk(n) = x_k(n) + theta_jk phi_jk(n-1)``,
    ``z_jk = (u_jk - m_jk) / d_jk``, ``phi(z) = -z exp(-z^2/2)``,
    ``y = sum_j w_j prod_k phi(z_jk) + sum_k a_k x_k``.

    The flat weight vector is ``[a_k, m_jk, d_jk, theta_jk, w_j]`` with j major
    (``m_11, m_12, m_21, ...``). Without ``weights`` they are drawn (seeded) for inputs of
    order one: scale the data, or pass weights. Every ``|d_jk|`` is kept at or above
    ``d_min``. Supported sizes: ``n_inputs`` in 1..6 and ``n_wavelons`` in
    {1, 2, 3, 4, 5, 6, 8, 10, 12, 16}.

    Parameters
    ----------
    n_inputs : int
        Number of inputs N_i.
    n_wavelons : int
        Number of product nodes N_w.
    seed : int
        Seed of the random initial weights (ignored when ``weights`` is given).
    weights : array_like, shape (n_weights,), optional
        The flat weight vector (units of the inputs: ``m`` like ``x``, ``d`` like ``x``,
        ``w`` and ``a`` like ``y`` per unit product and per unit ``x``).
    d_min : float
        Smallest allowed ``|d_jk|``, in the units of the inputs (> 0).
    sensitivity_limit : float
        Clip bound of the recurrent sensitivities of the exact gradient (> 0).

    Raises
    ------
    TypeError
        If a size or the seed is not an integer.
    ValueError
        For an unsupported size, a weight vector of the wrong length or with NaN, or a
        non-positive ``d_min`` or ``sensitivity_limit`` (the message names the argument).

    Examples
    --------
    >>> import numpy as np
    >>> import slidercrank as sc
    >>> net = sc.SRWNN(2, 3, seed=1)
    >>> net.n_weights
    23
    >>> net.run(np.zeros((4, 2))).shape
    (4,)
    """

    __slots__ = ("_net",)

    def __init__(
        self,
        n_inputs: int,
        n_wavelons: int,
        *,
        seed: int = 0,
        weights: ArrayLike | None = None,
        d_min: float = 1e-3,
        sensitivity_limit: float = 1e8,
    ) -> None:
        for name, v in (("n_inputs", n_inputs), ("n_wavelons", n_wavelons), ("seed", seed)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise TypeError(f"{name} must be an integer, got {type(v).__name__}")
            if v < 0:
                raise ValueError(f"{name} must not be negative, got {v}")
        self._net = _native.SRWNN(
            int(n_inputs),
            int(n_wavelons),
            seed=int(seed),
            weights=None if weights is None else np.asarray(weights, dtype=np.float64),
            d_min=float(d_min),
            sensitivity_limit=float(sensitivity_limit),
        )

    @classmethod
    def _wrap(cls, native: _native.SRWNN) -> SRWNN:
        obj = cls.__new__(cls)
        obj._net = native
        return obj

    @classmethod
    def paper(cls) -> SRWNN:
        """The paper's initial weights, eq. (58): inputs (e4, de4), 2 product nodes.

        Returns
        -------
        SRWNN
            A (2, 2) network with the weights of eq. (58) and a zero memory.

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.SRWNN.paper()
        SRWNN(n_inputs=2, n_wavelons=2, n_weights=16)
        """
        return cls._wrap(_native.SRWNN.paper())

    @classmethod
    def tuned(cls) -> SRWNN:
        """The network the tuned hybrid controller ships with.

        Its offline weights, before any online adaptation: 5 inputs (the tuned input spec,
        see :func:`teacher_data` with ``inputs="tuned"``), 8 product nodes, output in units of
        the tuned output scale (10 N).

        Returns
        -------
        SRWNN
            A new network with the tuned weights and configuration, memory reset.

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.SRWNN.tuned()
        SRWNN(n_inputs=5, n_wavelons=8, n_weights=133)
        """
        return cls._wrap(_native.SRWNN.tuned())

    # -- sizes and configuration ----------------------------------------------------------

    @property
    def n_inputs(self) -> int:
        """Number of inputs N_i."""
        return self._net.n_inputs

    @property
    def n_wavelons(self) -> int:
        """Number of product nodes N_w."""
        return self._net.n_wavelons

    @property
    def n_weights(self) -> int:
        """Length of the flat weight vector, N_i + 3 N_i N_w + N_w."""
        return self._net.n_weights

    @property
    def d_min(self) -> float:
        """Smallest allowed |d_jk|."""
        return self._net.d_min

    @property
    def sensitivity_limit(self) -> float:
        """Clip bound of the recurrent sensitivities (exact mode)."""
        return self._net.sensitivity_limit

    @property
    def native(self) -> _native.SRWNN:
        """The underlying Rust object."""
        return self._net

    # -- weights ---------------------------------------------------------------------------

    @property
    def weights(self) -> FloatArray:
        """A copy of the flat weight vector; assigning sets all weights (dilation guard
        applied; the memory is kept, call :meth:`reset` for a clean start)."""
        return self._net.weights

    @weights.setter
    def weights(self, value: ArrayLike) -> None:
        self._net.weights = np.asarray(value, dtype=np.float64)

    def layout(self) -> dict[str, slice]:
        """The slice of each group of eq. (27) in the flat vector.

        Returns
        -------
        dict of str to slice
            For ``a``, ``m``, ``d``, ``theta`` and ``w``, in that order.

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.SRWNN.paper().layout()["w"]
        slice(14, 16, None)
        """
        ni, nw = self.n_inputs, self.n_wavelons
        nn = ni * nw
        starts = [0, ni, ni + nn, ni + 2 * nn, ni + 3 * nn, ni + 3 * nn + nw]
        return {g: slice(starts[i], starts[i + 1]) for i, g in enumerate(GROUPS)}

    def parts(self) -> dict[str, FloatArray]:
        """The weights by group (copies).

        Returns
        -------
        dict of str to ndarray
            ``a`` (N_i,), ``m``, ``d``, ``theta`` (N_w, N_i) and ``w`` (N_w,).

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.SRWNN(3, 2).parts()["m"].shape
        (2, 3)
        """
        w = self.weights
        out: dict[str, FloatArray] = {}
        for g, s in self.layout().items():
            v = w[s].copy()
            out[g] = v.reshape(self.n_wavelons, self.n_inputs) if g in ("m", "d", "theta") else v
        return out

    def weight_norm(self) -> float:
        """Euclidean norm of the flat weight vector.

        Returns
        -------
        float
            ``|W|`` (mixed units of the weights).

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.SRWNN.paper().weight_norm() > 0
        True
        """
        return float(np.linalg.norm(self.weights))

    # -- state -----------------------------------------------------------------------------

    @property
    def memory(self) -> FloatArray:
        """The memory phi_jk(n-1), shape (n_wavelons, n_inputs) (a copy)."""
        return self._net.memory

    @property
    def sensitivities(self) -> FloatArray:
        """d phi_jk(n-1) / d(m_jk, d_jk, theta_jk), shape (n_wavelons, n_inputs, 3)."""
        return self._net.sensitivities

    @property
    def sensitivity_clips(self) -> int:
        """Sensitivity entries clipped since the last reset (0: exact mode is exact)."""
        return self._net.sensitivity_clips

    def set_state(self, memory: ArrayLike, sensitivities: ArrayLike) -> None:
        """Restores the memory and the recurrent sensitivities.

        Parameters
        ----------
        memory : array_like, shape (n_wavelons, n_inputs)
            The memory phi_jk(n-1) (dimensionless wavelet values).
        sensitivities : array_like, shape (n_wavelons, n_inputs, 3)
            d phi_jk(n-1) / d(m_jk, d_jk, theta_jk).

        Raises
        ------
        ValueError
            For a wrong shape or a non-finite value (naming the argument).

        Examples
        --------
        >>> import slidercrank as sc
        >>> net = sc.SRWNN.paper()
        >>> net.set_state(net.memory + 0.1, net.sensitivities)
        >>> float(net.memory[0, 0])
        0.1
        """
        self._net.set_state(memory, sensitivities)

    def reset(self) -> None:
        """Zeroes the memory and the recurrent sensitivities (the weights stay).

        Examples
        --------
        >>> import slidercrank as sc
        >>> net = sc.SRWNN.paper()
        >>> _ = net.run([[0.5, 0.5]])
        >>> net.reset()
        >>> float(abs(net.memory).max())
        0.0
        """
        self._net.reset()

    # -- running ---------------------------------------------------------------------------

    def run(self, x: ArrayLike) -> FloatArray:
        """Runs the network over a sequence, carrying the memory from sample to sample.

        Parameters
        ----------
        x : array_like, shape (N, n_inputs)
            The inputs, in the units the weights expect (SI for the paper's network).

        Returns
        -------
        ndarray, shape (N,)
            The outputs y(n).

        Raises
        ------
        ValueError
            For a wrong shape or a non-finite input.

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.SRWNN.paper().run([[0.0, 0.0], [0.01, 0.0]]).shape
        (2,)
        """
        return self._net.run(x)

    def gradient(self, x_n: ArrayLike, mode: str = "exact") -> tuple[float, FloatArray]:
        """One more step like :meth:`run`, with the gradient of the output.

        Parameters
        ----------
        x_n : array_like, shape (n_inputs,)
            One input sample.
        mode : {"exact", "truncated"}
            ``"exact"`` differentiates through the whole sequence since :meth:`reset`
            (real-time recurrent learning); ``"truncated"`` holds phi(n-1) fixed (eqs. 29-33
            with the product rule that eq. 34 omits).

        Returns
        -------
        tuple of (float, ndarray of shape (n_weights,))
            ``(y_n, dy_n/dW)`` in the flat weight order.

        Raises
        ------
        ValueError
            For a wrong shape, a non-finite input or an unknown ``mode``.

        Examples
        --------
        >>> import slidercrank as sc
        >>> y, g = sc.SRWNN.paper().gradient([0.01, -0.02], mode="truncated")
        >>> g.shape
        (16,)
        """
        return self._net.gradient(x_n, mode)

    def evaluate(self, x: ArrayLike | Sequence[ArrayLike], y_target: Any) -> float:
        """The training loss on data: the mean of e^2/2 over every sample.

        Each sequence starts from a zero memory; the network itself is left unchanged.

        Parameters
        ----------
        x : array_like or list of array_like
            One sequence (N, n_inputs), several of equal length (S, N, n_inputs), or a list
            of (N_i, n_inputs) arrays.
        y_target : array_like or list of array_like
            The targets, (N,), (S, N) or a list of (N_i,) arrays, in the units of y.

        Returns
        -------
        float
            Mean of (y - y_target)^2 / 2.

        Raises
        ------
        ValueError
            For inconsistent shapes or non-finite data.
        TypeError
            If ``x`` is a list and ``y_target`` is not.

        Examples
        --------
        >>> import numpy as np
        >>> import slidercrank as sc
        >>> net = sc.SRWNN.paper()
        >>> y = net.copy().run(np.ones((3, 2)))
        >>> net.evaluate(np.ones((3, 2)), y)
        0.0
        """
        xs, ys = _as_sequences(x, y_target)
        return self._net.evaluate(xs, ys)

    def copy(self) -> SRWNN:
        """An independent copy (weights, configuration and state).

        Returns
        -------
        SRWNN
            The copy.

        Examples
        --------
        >>> import slidercrank as sc
        >>> net = sc.SRWNN.paper()
        >>> twin = net.copy()
        >>> twin.weights = twin.weights * 0
        >>> net.weight_norm() > 0
        True
        """
        return SRWNN._wrap(self._net.copy())

    def __copy__(self) -> SRWNN:
        return self.copy()

    def __deepcopy__(self, memo: dict[int, Any]) -> SRWNN:
        return self.copy()

    def __eq__(self, other: object) -> bool:
        """Equal networks have the same sizes, configuration, weights and recurrent state
        (memory, sensitivities, clip count), compared exactly: they give the same outputs
        from here on. A network and its blob (:meth:`to_bytes`) compare equal after
        :meth:`reset` (a blob holds no state; :func:`train` leaves the network reset). The
        :attr:`input_spec` a network carries is not compared (it does not change its
        outputs)."""
        if not isinstance(other, SRWNN):
            return NotImplemented
        a, b = self._net, other._net
        return (
            (a.n_inputs, a.n_wavelons, a.d_min, a.sensitivity_limit)
            == (b.n_inputs, b.n_wavelons, b.d_min, b.sensitivity_limit)
            and a.sensitivity_clips == b.sensitivity_clips
            and np.array_equal(a.weights, b.weights)
            and np.array_equal(a.memory, b.memory)
            and np.array_equal(a.sensitivities, b.sensitivities)
        )

    # Mutable (weights and state change), so not hashable.
    __hash__ = None  # type: ignore[assignment]

    def __getstate__(self) -> dict[str, Any]:
        return self.to_dict()

    def __setstate__(self, state: dict[str, Any]) -> None:
        self._net = SRWNN.from_dict(state)._net

    def __repr__(self) -> str:
        return (
            f"SRWNN(n_inputs={self.n_inputs}, n_wavelons={self.n_wavelons}, "
            f"n_weights={self.n_weights})"
        )

    # -- persistence -----------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description of the network.

        Returns
        -------
        dict
            Format and version, sizes, configuration, the flat weights and the recurrent
            state. Floats are Python floats (``json`` writes them with ``repr``, which
            round-trips exactly).

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.SRWNN.paper().to_dict()["n_wavelons"]
        2
        """
        return {
            "format": _FORMAT,
            "version": _VERSION,
            "n_inputs": self.n_inputs,
            "n_wavelons": self.n_wavelons,
            "d_min": self.d_min,
            "sensitivity_limit": self.sensitivity_limit,
            "layout": "[a_k, m_jk, d_jk, theta_jk, w_j], j major",
            "weights": [float(v) for v in self.weights],
            "memory": self.memory.tolist(),
            "sensitivities": self.sensitivities.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SRWNN:
        """The inverse of :meth:`to_dict`.

        Parameters
        ----------
        data : mapping
            A description written by :meth:`to_dict` (or read from its JSON).

        Returns
        -------
        SRWNN
            The network, with its recurrent state if ``data`` has one.

        Raises
        ------
        TypeError
            If ``data`` is not a mapping.
        ValueError
            For another format or version, a missing field, or invalid values.

        Examples
        --------
        >>> import slidercrank as sc
        >>> net = sc.SRWNN.paper()
        >>> bool((sc.SRWNN.from_dict(net.to_dict()).weights == net.weights).all())
        True
        """
        if not isinstance(data, Mapping):
            raise TypeError(f"data must be a mapping, got {type(data).__name__}")
        if data.get("format") != _FORMAT:
            raise ValueError(
                f"data is not an SRWNN description: expected the dict SRWNN.to_dict() writes "
                f"(format {_FORMAT!r}, version {_VERSION}, n_inputs, n_wavelons, weights, "
                f"d_min, sensitivity_limit, optionally memory and sensitivities), got "
                f"format {data.get('format')!r} and the keys {sorted(map(str, data))}"
            )
        if data.get("version") != _VERSION:
            raise ValueError(f"data has unsupported version {data.get('version')!r}")
        try:
            net = cls(
                int(data["n_inputs"]),
                int(data["n_wavelons"]),
                weights=np.asarray(data["weights"], dtype=np.float64),
                d_min=float(data["d_min"]),
                sensitivity_limit=float(data["sensitivity_limit"]),
            )
        except KeyError as e:
            raise ValueError(f"data is missing the field {e.args[0]!r}") from None
        if "memory" in data and "sensitivities" in data:
            net.set_state(
                np.asarray(data["memory"], dtype=np.float64),
                np.asarray(data["sensitivities"], dtype=np.float64),
            )
        return net

    def save(self, path: PathLike) -> None:
        """Writes the network (weights, configuration, state) as JSON.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write (overwritten).

        Raises
        ------
        OSError
            If the file cannot be written.

        Examples
        --------
        >>> import os, tempfile
        >>> import slidercrank as sc
        >>> path = os.path.join(tempfile.mkdtemp(), "net.json")
        >>> sc.SRWNN.paper().save(path)
        >>> sc.SRWNN.load(path).n_inputs
        2
        """
        with open(path, "w", encoding="utf-8") as f:
            json.dump(self.to_dict(), f, indent=1, allow_nan=False)
            f.write("\n")

    @classmethod
    def load(cls, path: PathLike) -> SRWNN:
        """Reads a network written by :meth:`save` (bit-exact).

        Parameters
        ----------
        path : str or os.PathLike
            The JSON file.

        Returns
        -------
        SRWNN
            The network, weights and state exactly as saved.

        Raises
        ------
        OSError
            If the file cannot be read.
        ValueError
            If it is not an SRWNN description (see :meth:`from_dict`).

        Examples
        --------
        >>> import os, tempfile
        >>> import slidercrank as sc
        >>> path = os.path.join(tempfile.mkdtemp(), "net.json")
        >>> sc.SRWNN.paper().save(path)
        >>> sc.SRWNN.load(path).weight_norm() == sc.SRWNN.paper().weight_norm()
        True
        """
        with open(path, encoding="utf-8") as f:
            return cls.from_dict(json.load(f))

    # -- export for firmware ---------------------------------------------------------------

    def to_bytes(self, dtype: str = "f64") -> bytes:
        """The weight blob for firmware.

        A 16-byte header (magic ``b"SRWN"``, format version, dtype, sizes), ``d_min``,
        ``sensitivity_limit`` and the flat weights as little-endian ``dtype``, then a CRC-32
        (layout: docs/srwnn.md). The firmware crate loads it with ``Srwnn::<f32 | f64, NI,
        NW>::from_le_bytes`` (or ``Weights::from_le_bytes``), Python with :meth:`from_bytes`.
        The recurrent state is not included.

        Parameters
        ----------
        dtype : {"f64", "f32"}
            The float type of the values in the blob (f32: rounded to nearest).

        Returns
        -------
        bytes
            The blob.

        Raises
        ------
        ValueError
            For an unknown ``dtype``, or a weight that does not fit in ``dtype``.
        TypeError
            If ``dtype`` is not a str.

        Examples
        --------
        >>> import slidercrank as sc
        >>> net = sc.SRWNN.paper()
        >>> blob = net.to_bytes()
        >>> len(blob), blob[:4]
        (164, b'SRWN')
        >>> sc.SRWNN.from_bytes(blob) == net
        True
        """
        _check_dtype(dtype)
        return self._net.to_bytes(dtype)

    @classmethod
    def from_bytes(cls, data: bytes | bytearray | memoryview) -> SRWNN:
        """The network of a blob written by :meth:`to_bytes`.

        Parameters
        ----------
        data : bytes-like
            A blob of either dtype (f32 values are widened exactly).

        Returns
        -------
        SRWNN
            The network, memory reset.

        Raises
        ------
        ValueError
            For a blob with the wrong magic, version, dtype code, sizes, length or checksum,
            or non-finite values (the message says which).
        TypeError
            If ``data`` is not bytes-like.

        Examples
        --------
        >>> import slidercrank as sc
        >>> net = sc.SRWNN.from_bytes(sc.SRWNN.paper().to_bytes("f32"))
        >>> net.n_inputs, net.n_wavelons
        (2, 2)
        """
        return cls._wrap(_native.SRWNN.from_bytes(data))

    @property
    def input_spec(self) -> dict[str, Any] | None:
        """The hybrid normalization the network was trained for, or None.

        A dict ``features`` (one name per input, e.g. ``"e4"``, ``"ref_pos"``), ``offset``,
        ``scale`` (the input is ``(feature - offset) * scale``) and ``output_scale`` (N per
        network unit). A network that has one writes it into its blob (version 2) and its
        :meth:`to_rust` source, and a hybrid run with it uses it instead of its preset's; one
        without (None) takes the preset's (``"tuned"``: ``InputSpec::extended``, 10 N).

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.SRWNN.tuned().input_spec["features"]
        ['e4', 'de4', 'ref_pos', 'ref_vel', 'ref_acc']
        >>> sc.SRWNN.paper().input_spec is None
        True
        """
        return self._net.input_spec

    def with_input_spec(self, spec: Mapping[str, Any] | None) -> SRWNN:
        """A copy of the network that carries the hybrid normalization ``spec``.

        Parameters
        ----------
        spec : dict or None
            ``features``, ``offset``, ``scale``, ``output_scale`` as :attr:`input_spec` gives
            them (e.g. :func:`slidercrank.hybrid_normalization`); None removes it.

        Returns
        -------
        SRWNN
            The copy (weights, configuration and state of this one).

        Raises
        ------
        ValueError
            For a wrong length, an unknown feature, a non-finite offset, a zero or non-finite
            scale, an output scale not > 0 (named).

        Examples
        --------
        >>> import slidercrank as sc
        >>> spec = sc.hybrid_normalization(sc.SliderCrank(l1=0.15, l2=0.45, lc1=0.075, lc2=0.225))
        >>> net = sc.SRWNN.tuned().with_input_spec(spec)
        >>> net.input_spec["offset"][2]
        0.15
        >>> sc.SRWNN.from_bytes(net.to_bytes()) == net
        True
        """
        if spec is None:
            return SRWNN._wrap(self._net.with_input_spec(None, None, None, None))
        if not isinstance(spec, Mapping):
            raise TypeError(f"spec must be a dict or None, got {type(spec).__name__}")
        missing = [k for k in ("features", "offset", "scale", "output_scale") if k not in spec]
        if missing:
            raise ValueError(f"spec lacks {', '.join(missing)}")
        return SRWNN._wrap(
            self._net.with_input_spec(
                [str(f) for f in spec["features"]],
                [float(v) for v in spec["offset"]],
                [float(v) for v in spec["scale"]],
                float(spec["output_scale"]),
            )
        )

    def to_rust(self, name: str, dtype: str = "f64") -> str:
        """Rust source declaring the weights and configuration as constants.

        ``pub const {name}: slidercrank_control::srwnn::Weights<{dtype}, NI, NW>`` and
        ``pub const {name}_CONFIG: slidercrank_control::srwnn::SrwnnConfig<{dtype}>``, for a
        firmware crate to ``include!`` or paste; a network with an :attr:`input_spec` also
        gets ``{name}_INPUTS: slidercrank_control::hybrid::InputSpec<{dtype}, NI>`` and
        ``{name}_OUTPUT_SCALE: {dtype}``. The literals are the shortest decimals that
        read back to the same values, so the constants are bit-exact.

        Parameters
        ----------
        name : str
            The constant's name, a Rust identifier.
        dtype : {"f64", "f32"}
            The float type of the constants.

        Returns
        -------
        str
            The Rust source.

        Raises
        ------
        ValueError
            If ``name`` is not a Rust identifier, or for an unknown ``dtype``.
        TypeError
            If ``name`` or ``dtype`` is not a str.

        Examples
        --------
        >>> import slidercrank as sc
        >>> src = sc.SRWNN.paper().to_rust("PAPER")
        >>> "pub const PAPER: slidercrank_control::srwnn::Weights<f64, 2, 2>" in src
        True
        """
        if not isinstance(name, str):
            raise TypeError(f"name must be a str, got {type(name).__name__}")
        _check_dtype(dtype)
        return self._net.to_rust(name, dtype)


def _check_dtype(dtype: object) -> None:
    if not isinstance(dtype, str):
        raise TypeError(f"dtype must be 'f32' or 'f64', got {type(dtype).__name__}")


def _as_sequences(x: Any, y: Any) -> tuple[Any, Any]:
    """Lists of sequences stay lists (of float64 arrays); arrays become float64 arrays."""
    if isinstance(x, (list, tuple)):
        if not isinstance(y, (list, tuple)):
            raise TypeError("y_target must be a list of 1-D arrays when x is a list of sequences")
        return (
            [np.asarray(v, dtype=np.float64) for v in x],
            [np.asarray(v, dtype=np.float64) for v in y],
        )
    return np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)


def train(
    net: SRWNN,
    x: ArrayLike | Sequence[ArrayLike],
    y_target: Any,
    epochs: int = 200,
    lr: float | Mapping[str, float] | None = None,
    *,
    mode: str = "exact",
    optimizer: str = "sgd",
    momentum: float = 0.9,
    beta1: float = 0.9,
    beta2: float = 0.999,
    eps: float = 1e-8,
    shuffle: bool = True,
    seed: int = 0,
    progress: bool = False,
    callback: Callable[[int, float], bool | None] | None = None,
) -> FloatArray:
    """Offline training (eqs. 25-28) of ``net`` in place; returns the loss history.

    ``x``: one sequence (N, n_inputs), several of equal length (S, N, n_inputs), or a list of
    (N_i, n_inputs) arrays; ``y_target`` correspondingly (N,), (S, N) or a list. The memory is
    reset at the start of every sequence, whole sequences are shuffled each epoch (seeded),
    the samples inside a sequence keep their order.

    ``lr``: one rate for all groups or ``dict(a=, m=, d=, theta=, w=)`` (eq. 27); default
    0.01. ``optimizer``: ``"sgd"`` (the paper's plain gradient descent), ``"momentum"`` or
    ``"adam"``. ``mode``: ``"exact"`` (real-time recurrent learning) or ``"truncated"``.

    The loss of an epoch is the mean of e^2/2 over its samples, each error taken before its
    update. Rust does the work with the GIL released; ``progress=True`` shows a tqdm bar and
    ``callback(epoch, loss)`` is called after each epoch (returning ``False`` stops).
    Ctrl-C interrupts between epochs (the weights are then those after the last epoch).

    Parameters
    ----------
    net : SRWNN
        The network, trained in place.
    x : array_like or list of array_like
        The inputs (see above), in the units the weights expect.
    y_target : array_like or list of array_like
        The targets, in the units of y.
    epochs : int
        Number of passes over the data (>= 0).
    lr : float or dict of str to float, optional
        Learning rate(s), per unit of the loss gradient (default 0.01).
    mode : {"exact", "truncated"}
        The gradient (see :meth:`SRWNN.gradient`).
    optimizer : {"sgd", "momentum", "adam"}
        The update rule.
    momentum : float
        Momentum coefficient of ``"momentum"``, in [0, 1).
    beta1, beta2, eps : float
        Adam's moment decay rates, in [0, 1), and its denominator offset (> 0).
    shuffle : bool
        Whether to shuffle whole sequences each epoch.
    seed : int
        Seed of the shuffling (>= 0).
    progress : bool
        Show a tqdm progress bar.
    callback : callable, optional
        ``callback(epoch, loss)`` after each epoch; returning ``False`` stops.

    Returns
    -------
    ndarray, shape (epochs_run,)
        The loss of each epoch run.

    Raises
    ------
    TypeError
        If ``net`` is not an ``SRWNN``, ``epochs`` not an integer or ``lr`` of the wrong kind.
    ValueError
        For bad data or settings (naming the argument): negative ``epochs`` or ``seed``,
        unknown ``mode`` or ``optimizer``, an unknown group in ``lr``, inconsistent shapes.

    Examples
    --------
    >>> import numpy as np
    >>> import slidercrank as sc
    >>> teacher, net = sc.SRWNN(2, 2, seed=1), sc.SRWNN(2, 2, seed=2)
    >>> x = np.random.default_rng(0).uniform(-1, 1, (200, 2))
    >>> loss = sc.train(net, x, teacher.run(x), epochs=20, lr=0.05)
    >>> bool(loss[-1] < loss[0])
    True
    """
    if not isinstance(net, SRWNN):
        raise TypeError(f"net must be an SRWNN, got {type(net).__name__}")
    if isinstance(epochs, bool) or not isinstance(epochs, (int, np.integer)):
        raise TypeError(f"epochs must be an integer, got {type(epochs).__name__}")
    if epochs < 0:
        raise ValueError(f"epochs must not be negative, got {epochs}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if lr is not None and not isinstance(lr, (int, float, np.floating, np.integer)):
        if not isinstance(lr, Mapping):
            raise TypeError(f"lr must be a number or a dict, got {type(lr).__name__}")
        lr = {str(k): float(v) for k, v in lr.items()}
    elif lr is not None:
        lr = float(lr)
    xs, ys = _as_sequences(x, y_target)

    bar: Any = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=int(epochs), desc="SRWNN training", unit="epoch")

    def on_epoch(epoch: int, loss: float) -> bool:
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{loss:.4g}")
        if callback is not None:
            r = callback(epoch, loss)
            if r is False:
                return False
        return True

    try:
        return _native.train_srwnn(
            net.native,
            xs,
            ys,
            epochs=int(epochs),
            lr=lr,
            mode=mode,
            optimizer=optimizer,
            momentum=momentum,
            beta1=beta1,
            beta2=beta2,
            eps=eps,
            shuffle=bool(shuffle),
            seed=int(seed),
            callback=on_epoch if (bar is not None or callback is not None) else None,
        )
    finally:
        if bar is not None:
            bar.close()


#: The input specs :func:`teacher_data` knows: the network inputs of the hybrid preset of that
#: name (and its output scale, sliding surface and observer).
INPUT_SPECS: tuple[str, ...] = ("tuned", "paper")

_TEACHER_KEYS = ("kp", "kv", "delta", "force_limit")


@overload
def teacher_data(
    *,
    mech: _native.SliderCrank | None = ...,
    reference: ReferenceLike | Sequence[ReferenceLike] | None = ...,
    runs: int = ...,
    t_final: float = ...,
    dt: float = ...,
    inertia_range: tuple[float, float] = ...,
    noise_std: float | Sequence[float] = ...,
    seed: int = ...,
    inputs: str = ...,
    observer: bool = ...,
    theta0_offset: float = ...,
    omega0_offset: float = ...,
    teacher: Mapping[str, float] | None = ...,
    record: Literal[False] = False,
    input_spec: Mapping[str, Any] | None = ...,
) -> tuple[FloatArray, FloatArray]: ...


@overload
def teacher_data(
    *,
    mech: _native.SliderCrank | None = ...,
    reference: ReferenceLike | Sequence[ReferenceLike] | None = ...,
    runs: int = ...,
    t_final: float = ...,
    dt: float = ...,
    inertia_range: tuple[float, float] = ...,
    noise_std: float | Sequence[float] = ...,
    seed: int = ...,
    inputs: str = ...,
    observer: bool = ...,
    theta0_offset: float = ...,
    omega0_offset: float = ...,
    teacher: Mapping[str, float] | None = ...,
    record: Literal[True],
    input_spec: Mapping[str, Any] | None = ...,
) -> tuple[FloatArray, FloatArray, dict[str, FloatArray]]: ...


def teacher_data(
    *,
    mech: _native.SliderCrank | None = None,
    reference: ReferenceLike | Sequence[ReferenceLike] | None = None,
    runs: int = 8,
    t_final: float = 5.0,
    dt: float = 1e-3,
    inertia_range: tuple[float, float] = (0.7, 1.3),
    noise_std: float | Sequence[float] = 0.0,
    seed: int = 0,
    inputs: str = "tuned",
    observer: bool = True,
    theta0_offset: float = 0.1,
    omega0_offset: float = 0.5,
    teacher: Mapping[str, float] | None = None,
    record: bool = False,
    input_spec: Mapping[str, Any] | None = None,
) -> tuple[FloatArray, FloatArray] | tuple[FloatArray, FloatArray, dict[str, FloatArray]]:
    """Training data for a hybrid controller's network: closed-loop runs of a mechanism under
    the model-based teacher, as the inputs the hybrid's network would see and the force it
    should produce.

    The inputs are computed with the hybrid's own input spec (``InputSpec::evaluate`` of the
    control crate, the function the controller calls in the loop) from what a controller
    measures: the positions with ``noise_std`` noise and, with ``observer=True``, the
    velocities of the preset's observer (on ``mech``). The teacher (docs/srwnn.md) is
    crank-space computed torque on the nominal model ``mech`` plus PD on the crank error; it
    acts on the true state. Each run draws the true plant's mass and inertia factor uniformly
    in ``inertia_range`` and the initial crank-angle and speed offsets (seeded by ``seed``).

    Parameters
    ----------
    mech : SliderCrank, optional
        The nominal mechanism (default ``sc.SliderCrank()``, Table 1 of the paper).
    reference : Sine, PointToPoint, MultiSine, SampledReference or list of them, optional
        The slider reference: one for every run, or a list (or tuple) of one per run (its
        length must equal ``runs``). The teacher tracks the crank reference the closed chain
        implies (``theta1``, ``omega1``, ``alpha1`` of the reference sample) and every run
        starts on its reference (plus the random offsets). Each must fit ``mech``: inside the
        stroke, and off the dead centres except a sine (see ``sc.Sine``). Default: the
        paper's sine on this mechanism, full stroke at 2.5133 rad/s (``0.3 sin(2.5133 t) +
        0.3`` m on the paper's mechanism, offset = amplitude = stroke / 2 on another).
        :func:`slidercrank.training.reference_family` draws a family of them.
    runs : int
        Number of runs (>= 1).
    t_final : float
        Duration of each run, s (> 0). N = round(t_final / dt) samples per run.
    dt : float
        Sample time, s (> 0).
    inertia_range : tuple of float
        Range ``(lo, hi)`` of the factor on the true plant's masses and inertias (> 0).
    noise_std : float or sequence of 4 floats
        Standard deviation of the position measurement noise, rad / m (>= 0).
    seed : int
        Seed of the plants, initial states and noise.
    inputs : {"tuned", "paper"}
        The input spec: ``"tuned"`` (the tuned hybrid's 5 scaled inputs e4 in mm, de4 in cm/s
        and the normalized reference a_d, da_d, dda_d; output scale 10 N; :meth:`SRWNN.tuned`
        is a network for it) or ``"paper"`` (e4, de4 in SI units; output scale 1 N).
    observer : bool
        Velocities from the preset's observer (True) or the true ones (False).
    theta0_offset : float
        Half-range of the initial crank-angle offset, rad (>= 0).
    omega0_offset : float
        Half-range of the initial crank-speed offset, rad/s (>= 0).
    teacher : mapping of str to float, optional
        Overrides of the teacher's gains ``kp`` (1/s^2, default 400), ``kv`` (1/s, 40),
        ``delta`` (m/rad, 0.02) and ``force_limit`` (N, 200).
    record : bool
        Also return the recorded samples (a dict, see below).
    input_spec : dict, optional
        A hybrid normalization (``features``, ``offset``, ``scale``, ``output_scale``, as
        :func:`slidercrank.hybrid_normalization` derives it for a mechanism; 5 inputs) that
        replaces the input spec and output scale of ``inputs`` (whose sliding-surface slope
        and observer stay).

    Returns
    -------
    x : ndarray, shape (runs, N, n_inputs)
        The network inputs, in the units of the input spec.
    y : ndarray, shape (runs, N)
        The teacher's force divided by the preset's output scale, so ``sc.train(net, x, y)``
        fits ``net`` to what the hybrid adds, ``U_NN = output_scale * net(x)``.
    record : dict of str to ndarray
        Only with ``record=True``: every recorded sample, arrays of shape (runs, N) in SI
        units: ``t`` (s), the reference ``a_ref``, ``da_ref``, ``dda_ref`` (m, m/s, m/s^2) and
        ``theta1_ref``, ``omega1_ref``, ``alpha1_ref`` (rad, rad/s, rad/s^2), the true state
        ``a``, ``da``, ``theta1``, ``omega1``, the teacher's ``force`` (N), what a controller
        measures ``q_meas`` and estimates ``qd_hat`` (runs, N, 4), and ``inertia_scale``
        (runs,), the true plant's mass and inertia factor of each run.

    Raises
    ------
    ValueError
        For an unknown ``inputs`` or teacher key, a reference that does not fit ``mech``
        (``reference[3]: ...`` names it in a list), a list of references whose length is not
        ``runs``, a bad setting (named as spelled), or more than 1e7 samples in all
        (``runs * t_final / dt``).
    TypeError
        For a ``mech``, ``reference``, ``teacher`` or ``inertia_range`` of the wrong type.

    Examples
    --------
    >>> import slidercrank as sc
    >>> x, y = sc.teacher_data(runs=2, t_final=0.5)
    >>> x.shape, y.shape
    ((2, 500, 5), (2, 500))
    >>> moves = [sc.PointToPoint(start=0.1, end=e, duration=0.4) for e in (0.3, 0.5)]
    >>> x, y, rec = sc.teacher_data(reference=moves, runs=2, t_final=0.5, record=True)
    >>> float(rec["a_ref"][1, -1])
    0.5
    """
    if reference is not None and not isinstance(reference, (list, tuple, *_REFERENCE_TYPES)):
        raise TypeError(
            "reference must be a Sine, PointToPoint, MultiSine, SampledReference or a list "
            f"of them, got {type(reference).__name__}"
        )
    if not isinstance(record, (bool, np.bool_)):
        raise TypeError(f"record must be a bool, got {type(record).__name__}")
    if mech is not None and not isinstance(mech, _native.SliderCrank):
        raise TypeError(f"mech must be a SliderCrank, got {type(mech).__name__}")
    if not isinstance(inputs, str) or inputs not in INPUT_SPECS:
        names = ", ".join(map(repr, INPUT_SPECS))
        raise ValueError(f"inputs must be one of {names}, got {inputs!r}")
    for name, v in (("runs", runs), ("seed", seed)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise TypeError(f"{name} must be an integer, got {type(v).__name__}")
        if v < 0:
            raise ValueError(f"{name} must not be negative, got {v}")
    if not isinstance(observer, (bool, np.bool_)):
        raise TypeError(f"observer must be a bool, got {type(observer).__name__}")
    try:
        lo, hi = (float(r) for r in inertia_range)
    except (TypeError, ValueError):
        raise TypeError(
            f"inertia_range must be a pair of numbers (low, high), got {inertia_range!r}"
        ) from None
    gains: dict[str, float] = {}
    if teacher is not None:
        if not isinstance(teacher, Mapping):
            raise TypeError(f"teacher must be a dict, got {type(teacher).__name__}")
        for k, g in teacher.items():
            if k not in _TEACHER_KEYS:
                raise ValueError(
                    f"teacher has unknown key {k!r} (allowed: {', '.join(_TEACHER_KEYS)})"
                )
            gains[str(k)] = float(g)
    x, y, scale, rec = _native.hybrid_teacher_data(
        mech=mech,
        reference=list(reference) if isinstance(reference, tuple) else reference,
        inputs=inputs,
        runs=int(runs),
        t_final=float(t_final),
        dt=float(dt),
        inertia_range=(lo, hi),
        noise_std=np.asarray(noise_std, dtype=np.float64),
        observer=bool(observer),
        theta0_offset=float(theta0_offset),
        omega0_offset=float(omega0_offset),
        seed=int(seed),
        record=bool(record),
        input_spec=None if input_spec is None else dict(input_spec),
        **gains,
    )
    if rec is None:
        return x, y
    out: dict[str, FloatArray] = dict(rec)
    out["inertia_scale"] = scale
    return x, y, out
