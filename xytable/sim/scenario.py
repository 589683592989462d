"""A run's one description: :class:`Scenario`, a frozen dataclass of everything that defines a run.

    s = Scenario.from_names("circle", compensator="nn", radius_m=0.05)   # run()'s keywords
    s = Scenario.from_toml(pathlib.Path("s.toml").read_text())          # a scenario file
    s.replace(**{"path.radius_m": 0.02, "compensator.name": "none"})    # what a sweep varies
    s.digest()                                                          # a sweep's cache key
    xytable.run(s)

Its dotted names are the scenario file's keys (:mod:`xytable.sim.scenario_keys`,
the one list of run options, from which the CLI's options are generated too).
Building a Scenario checks it whole, before anything runs: each value by the
object it builds, then what spans several (a stable loop, a reference inside
the travel, a duration within the bound), each refusal naming its key.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from xytable.control.nn_weights import NNWeights, load_weights
from xytable.core import registry
from xytable.core.files import WEIGHTS_MAX_BYTES, read_bytes
from xytable.core.law import CompensatorLaw, FrictionLaw
from xytable.core.validate import InputError, InputTypeError
from xytable.paths import PATHS, Circle, Path, make_path
from xytable.physics.drive import MOTOR_SHARE
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.karnopp import KARNOPP
from xytable.physics.params import FrictionParams, Params
from xytable.physics.variation import Variation
from xytable.sim import scenario_checks
from xytable.sim.laws import pair as _pair
from xytable.sim.laws import parts, plant_laws
from xytable.sim.scenario_checks import ScenarioError
from xytable.sim.scenario_file import SCENARIO_SCHEMA_VERSION, at, check_recorded, values_of_toml
from xytable.sim.scenario_key import MISSING
from xytable.sim.scenario_keys import DIGEST_FREE, KEYS
from xytable.sim.scenario_names import apply_keys, dotted_names

if TYPE_CHECKING:  # the engines load with a run, not with a scenario
    from xytable.engine.plants import Plant


@dataclass(frozen=True)
class Scenario:
    """Everything that defines a run: what :func:`xytable.run`, :func:`xytable.batch.run_batch`,
    :class:`xytable.Simulation`, sweeps, compare and robustness take.

    A frozen dataclass, checked whole when it is built (nothing runs, nothing is allocated).  ``friction`` and
    ``compensator`` are per axis (X, Y): laws, or for the compensator names (``a+b`` a sum), which adapt to the
    run when it is prepared.  ``params`` is the machine and the servo; the plant's friction is only in
    ``friction``.  Build one with :meth:`from_names`, :meth:`from_toml` or :meth:`replace` rather than field by
    field.

    Parameters
    ----------
    path : xytable.paths.Path, default Circle()
        The reference (positions in m, its own period in s).
    friction : tuple of FrictionLaw, default (KARNOPP, KARNOPP)
        The plant's friction law per axis (forces in N).
    compensator : tuple of (str or CompensatorLaw), default ("none", "none")
        u_c (N) per axis, by name or as a law object (used as it is).
    params : Params, default Params()
        The machine (masses in kg, travel in m) and the servo (gains in 1/s, rad/s and s); its ``friction``
        must be Table 1's (the levels live in ``friction``).
    variation : Variation, optional
        The plant's friction levels scaled, spread (%), drifting or rippling; the compensator is not told.
    plant : {"mujoco", "analytic"} or plant object, default "mujoco"
        The MJCF table, its analytic twin, or a plant object to reuse (made with these ``params``).
    engine : {"auto", "fast", "python"}, default "auto"
        The engine that steps the loop.
    duration_s : float, optional
        Simulated time (s); None: the path's default for this loop (:attr:`duration`).
    max_samples : int, optional
        Bound on the run's 250 us samples; None: :data:`xytable.sim.bounds.MAX_SAMPLES` (10 min).
    weights : xytable.control.nn_weights.NNWeights, optional
        The network of ``nn`` and ``nn-online``; None: the shipped one.
    nominal_friction : tuple of FrictionParams, optional
        What the model-based compensators by name believe, per axis (N, m/s, N s/m).
    model_params : {"plant", "nominal"}, default "plant"
        ``nominal``: an oracle compensator believes Table 1, not the plant.
    repeats : int, default 1
        Seeded repeats (:func:`xytable.batch.run_ensemble`); :func:`xytable.run` takes one.
    seed : int, default 0
        The ensemble's seed.
    metrics : bool, default True
        Whether the run evaluates its metrics (and so must be long enough for a settled period).
    weights_file, nominal_file : str, default ""
        Where ``weights`` and ``nominal_friction`` were read from ("": not from a file).
    out_dir : str, default "out/run"
        Where the CLI writes; not part of what the run is.
    formats : tuple of str, default ("npz",)
        The CLI's output formats.

    Raises
    ------
    xytable.sim.scenario_checks.ScenarioError
        An InputError naming the dotted key at fault (``path.radius_m``, ``run.duration_s``, ...): a reference
        outside the travel, a path repeating in under 20 samples, unstable gains, a duration out of bounds or
        too short for the metrics, a plant friction the amplifier cannot break away, ...
    xytable.sim.scenario_checks.ScenarioTypeError
        A field of the wrong type (also an InputTypeError).

    Examples
    --------
    >>> from xytable import Scenario
    >>> s = Scenario.from_names("circle", compensator="nn", plant="analytic", radius_m=0.05)
    >>> s.path.radius_m, s.compensator, s.friction[0].name
    (0.05, ('nn', 'nn'), 'karnopp')
    >>> s.duration > s.path.period_s            # the default: the run-in, then a settled period (s)
    True
    >>> len(s.digest())                          # a sweep's cache key: what the run is
    24
    """

    path: Path = field(default_factory=Circle)
    friction: tuple[FrictionLaw, FrictionLaw] = (KARNOPP, KARNOPP)
    compensator: tuple[str | CompensatorLaw, str | CompensatorLaw] = ("none", "none")
    params: Params = field(default_factory=Params)
    variation: Variation | None = None
    plant: str | Plant = "mujoco"  # "mujoco", "analytic", or a plant object to reuse (its model loaded once)
    drive: str = "preloaded"  # the compliant plants' feed drive (xytable.physics.drive)
    feedback: str = "semi-closed"  # the compliant plants' position loop: the motor, or a scale on the carriage
    motor_share: float = MOTOR_SHARE  # the compliant plants' part of each friction level on the motor side
    friction_motor: str = ""  # the compliant plants' motor-side law by name; "": the plant's law, split
    engine: str = "auto"
    duration_s: float | None = None  # None: the path's own, long enough for its settled periods
    max_samples: int | None = None  # None: xytable.sim.bounds.MAX_SAMPLES (10 min)
    weights: NNWeights | None = None  # the network of nn and nn-online; None: the shipped one
    nominal_friction: tuple[FrictionParams, FrictionParams] | None = None  # what model-based laws believe
    model_params: str = "plant"  # "nominal": the model compensator believes Table 1, not the plant
    repeats: int = 1  # seeded repeats (xytable.batch.run_ensemble)
    seed: int = 0
    metrics: bool = True
    weights_file: str = ""  # where weights and nominal_friction were read from ("": not from a file)
    nominal_file: str = ""
    out_dir: str = "out/run"  # where the CLI writes; not part of what the run is
    formats: tuple[str, ...] = ("npz",)

    def __post_init__(self) -> None:
        scenario_checks.check(self)

    def __getstate__(self) -> dict[str, Any]:  # what it resolved is made again where it is unpickled
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for name, value in state.items():
            object.__setattr__(self, name, value)
        scenario_checks.check(self)

    # -- building ------------------------------------------------------------------------------------------------

    @classmethod
    def from_names(
        cls,
        path: str | Path = "circle",
        *,
        params: Params | None = None,
        weights: NNWeights | None = None,
        variation: Variation | None = None,
        nominal_friction: Any = None,
        metrics: bool = True,
        **names: Any,
    ) -> Scenario:
        """The Scenario of :func:`xytable.run`'s keywords: objects by keyword, every other setting by its key.

        ``names`` are the scenario file's dotted keys (``**{"controller.kv_rad_s": 60.0}``) or the short aliases
        the keys declare (``radius_m``, ``compensator``, ``duration_s``): the one table of them is
        :func:`xytable.sim.scenario_names.names_table`, in the API reference as "Scenario keys".  A None is the
        key's default.  ``compensator`` (``compensator.name``), ``friction`` (``plant.friction``) and
        ``plant`` (``plant.model``) also take objects: a law, an (X, Y) pair of laws or names, a plant object.
        A plant object brings its own params (``params`` must then be the same); ``params.friction``, where it
        is not Table 1's, becomes the Karnopp law's parameters (refused with another law by name).

        Parameters
        ----------
        path : str or xytable.paths.Path, default "circle"
            A registered path name (``circle``, ``steps``, ``square``, ``diamond``, ``eight``), with its fields
            among ``names``, or a path object.
        params : Params, optional
            The machine and the servo (kg, m, 1/s, rad/s, s); default the plant object's, else Table 1's.  The
            ``controller.*`` keys change it.
        weights : xytable.control.nn_weights.NNWeights, optional
            The network of ``nn`` and ``nn-online``; default the shipped one.
        variation : Variation, optional
            The plant's friction levels scaled, spread (%), drifting or rippling; the ``plant.*`` keys change it.
        nominal_friction : FrictionParams or tuple of FrictionParams, optional
            What the model-based compensators by name believe (N, m/s, N s/m), for both axes or per axis.
        metrics : bool, default True
            Whether the run evaluates its metrics; False allows a run too short for them.
        **names
            Dotted keys or their aliases, in the keys' units (m, s, N, Hz, ...).

        Returns
        -------
        Scenario
            The checked scenario.

        Raises
        ------
        InputTypeError
            ``params`` not a Params, ``path`` neither a name nor a Path, path fields given with a path object, or
            a law of the wrong kind.
        InputError
            An unknown name or a key given twice, a bad value, or a scenario that cannot run
            (:class:`~xytable.sim.scenario_checks.ScenarioError`, naming its key).

        Examples
        --------
        >>> from xytable import Params, Scenario
        >>> s = Scenario.from_names("square", compensator=("nn", "none"), plant="analytic", duration_s=0.5,
        ...                         metrics=False)
        >>> s.path.name, s.compensator, s.duration
        ('square', ('nn', 'none'), 0.5)
        >>> t = Scenario.from_names("circle", **{"path.radius_m": 0.05, "controller.sensors": "encoder"})
        >>> t == Scenario.from_names("circle", radius_m=0.05, params=Params().with_changes(
        ...     controller={"sensors": "encoder"}))
        True
        >>> Scenario.from_names("circle", radius_m=5.0)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        xytable.sim.scenario_checks.ScenarioError: path.radius_m: ...
        """
        dotted = dotted_names(names)
        plant = dotted.pop("plant.model", "mujoco")
        if not isinstance(plant, str) and hasattr(plant, "drive"):  # a compliant plant object: its drive's keys
            for key, value in (("plant.drive", plant.drive.name), ("plant.feedback", plant.feedback),
                               ("plant.motor_share", plant.motor_share),
                               ("plant.friction_motor", plant.friction_motor)):  # fmt: skip
                dotted.setdefault(key, value)
        if params is None:
            params = plant.params if not isinstance(plant, str) and hasattr(plant, "params") else Params()
        if not isinstance(params, Params):
            raise InputTypeError(f"params must be an xytable.Params, got {type(params).__name__}")
        if not isinstance(path, str | Path):
            raise InputTypeError(f"path must be a path name or an xytable.paths.Path, got {type(path).__name__}")
        if "path.name" in dotted:
            raise at(None, "path.name", "the path is from_names' first argument")
        if not isinstance(path, str) and any(k.startswith("path.") for k in dotted):
            raise InputTypeError("path parameters go with a path name; a path object has its own")
        laws = plant_laws(dotted.pop("plant.friction", "karnopp"), params)
        if params.friction != FrictionParams():
            params = dataclasses.replace(params, friction=FrictionParams())  # the law holds them now
        fields = dict(
            path=make_path(path) if isinstance(path, str) else path,
            friction=laws,
            compensator=_pair(dotted.pop("compensator.name", "none")),
            params=params,
            variation=variation,
            plant=plant,
            weights=weights,
            nominal_friction=None if nominal_friction is None else _pair(nominal_friction),
            metrics=metrics,
        )
        defaults = {f.name: f.default for f in dataclasses.fields(cls) if f.name not in fields}
        return cls._built(apply_keys({**defaults, **fields}, dotted))

    @classmethod
    def _built(cls, draft: Mapping[str, Any], where: tuple[str, str] | None = None) -> Scenario:
        try:
            return cls(**draft)
        except ScenarioError as exc:
            raise at(where, exc.key, exc.reason, like=exc) from None

    @classmethod
    def from_toml(cls, text: str, *, file: str = "<scenario>") -> Scenario:
        """The Scenario of a scenario file's text.

        The keys are the dotted names of :mod:`xytable.sim.scenario_keys` (``[path] radius_m = 0.05``); a key
        not given keeps :class:`Scenario`'s default.  A recorded digest of the network or the nominal law that
        the files no longer give is refused: the run would not be the recorded one.

        Parameters
        ----------
        text : str
            The TOML text of a scenario file (lengths in m, times in s, forces in N, as the keys name them).
        file : str, default "<scenario>"
            The file's name, for the refusals.

        Returns
        -------
        Scenario
            The checked scenario.

        Raises
        ------
        InputError
            Text that is not TOML; otherwise a :class:`~xytable.sim.scenario_checks.ScenarioError` as
            ``file:line: key``: a ``schema_version`` this xytable does not read, an unknown key, a bad value, a
            scenario that cannot run, or a recorded
            ``compensator.weights_digest`` or ``compensator.nominal_digest`` its file no longer gives.

        Examples
        --------
        >>> from xytable import Scenario
        >>> text = '''
        ... [path]
        ... name = "circle"
        ... radius_m = 0.05
        ... [plant]
        ... model = "analytic"
        ... '''
        >>> s = Scenario.from_toml(text, file="s.toml")
        >>> s.path.radius_m, s.plant
        (0.05, 'analytic')
        >>> Scenario.from_toml(text.replace("0.05", "5.0"), file="s.toml")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        xytable.sim.scenario_checks.ScenarioError: s.toml:4: path.radius_m: the circle reference reaches 5 m ...
        """
        if not isinstance(text, str):
            hint = ": decode it (.decode('utf-8'))" if isinstance(text, bytes | bytearray) else ""
            raise InputTypeError(
                f"Scenario.from_toml takes a scenario file's text (str), got {type(text).__name__}{hint}; "
                "pathlib.Path(file).read_text() reads one"
            )
        values = values_of_toml(text, file=file)
        s = cls()._replaced(values, where=(file, text))
        check_recorded(s, values, (file, text))
        return s

    def replace(self, **dotted: Any) -> Scenario:
        """A copy with some dotted keys changed, checked as a whole.

        Parameters
        ----------
        **dotted
            Scenario-file keys and their values (``**{"path.radius_m": 0.05}``), in the keys' units (m, s, N,
            Hz, ...); see :mod:`xytable.sim.scenario_keys`.  Another ``path.name`` starts from that path's
            defaults.

        Returns
        -------
        Scenario
            The changed, checked copy; this one is unchanged (it is frozen).

        Raises
        ------
        xytable.sim.scenario_checks.ScenarioError
            An unknown key, a bad value, both a circle's feed and its frequency, or a changed scenario that
            cannot run, each naming its key (an InputError; a ScenarioTypeError for a wrong type).

        Examples
        --------
        >>> from xytable import Scenario
        >>> s = Scenario.from_names("circle", compensator="nn", plant="analytic")
        >>> t = s.replace(**{"path.radius_m": 0.02, "compensator.name": "none"})
        >>> t.path.radius_m, t.compensator, s.path.radius_m
        (0.02, ('none', 'none'), 0.1)
        >>> s.replace(**{"path.radus_m": 0.02})
        Traceback (most recent call last):
        ...
        xytable.sim.scenario_checks.ScenarioError: path.radus_m: unknown key; did you mean path.radius_m?
        """
        return self._replaced(dotted)

    def _replaced(self, dotted: Mapping[str, Any], *, where: tuple[str, str] | None = None) -> Scenario:
        """:meth:`replace`; ``where``, the file name and text the values came from, for ``file:line`` refusals."""
        return self._built(self._draft(dotted, where=where), where)

    def draft(self, **dotted: Any) -> dict[str, Any]:
        """The fields :meth:`replace` would build a Scenario of, each value checked by what it builds, the
        whole not yet checked: for a command that takes part of a run (``xytable loop`` analyses any gains)."""
        return self._draft(dotted)

    def _draft(self, dotted: Mapping[str, Any], *, where: tuple[str, str] | None = None) -> dict[str, Any]:
        """:meth:`draft`; ``where`` as for :meth:`_replaced`."""
        return apply_keys({f.name: getattr(self, f.name) for f in dataclasses.fields(self)}, dotted, where=where)

    # -- reading ---------------------------------------------------------------------------------------------------

    def values(self) -> dict[str, Any]:
        """Every dotted key this scenario has, defaults included, in the file's order."""
        out = {}
        for name, key in KEYS.items():
            value = key.get(self)
            if value is not MISSING and value is not None:
                out[name] = value
        return out

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The complete scenario as the file's tables."""
        doc: dict[str, dict[str, Any]] = {}
        for dotted, value in self.values().items():
            table, _, key = dotted.partition(".")
            doc.setdefault(table, {})[key] = value
        return doc

    def to_toml(self) -> str:
        """The complete scenario file (tomli-w: the maintained writer of the format the standard library reads).

        Every key is written, defaults included, so that :meth:`from_toml` reads the same run back (``metrics``
        excepted: the file has no key for it, and a scenario read back evaluates its metrics).  A scenario
        the file cannot describe is refused rather than written as another run: a compensator given as a law
        object with parameters of its own, a law or path of the user's own, network weights or a nominal
        friction not read from a file, a plant object, or a machine other than Table 1's.

        Returns
        -------
        str
            The TOML text: the top-level ``schema_version``, then one table per section (``[path]``,
            ``[plant]``, ``[controller]``, ``[run]``, ...), in the keys' units (m, s, N, Hz).

        Raises
        ------
        InputError
            The scenario holds something the file cannot describe (named in the message).

        Examples
        --------
        >>> from xytable import Scenario
        >>> s = Scenario.from_names("circle", compensator="nn", plant="analytic", radius_m=0.05)
        >>> text = s.to_toml()
        >>> print(text[text.index("[path]") : text.index("[plant]")].strip())
        [path]
        name = "circle"
        start_phase = 0.0
        radius_m = 0.05
        frequency_hz = 0.5
        clockwise = false
        >>> Scenario.from_toml(text).digest() == s.digest()     # the same run
        True
        """
        import tomli_w

        unsaid = _not_in_file(self)
        if unsaid:
            raise InputError(f"a scenario file cannot describe {unsaid[0]}: the file would be another run")
        return tomli_w.dumps({"schema_version": SCENARIO_SCHEMA_VERSION, **self.to_dict()})

    def digest(self) -> str:
        """The first 24 hex digits of a SHA-256 of what the run is (not where it writes, nor its bound): a
        sweep's cache key.  Objects the file cannot name (law objects, a plant object) enter by what they are."""
        described = {k: v for k, v in self.values().items() if not k.startswith(DIGEST_FREE)}
        rest = {
            "params": dataclasses.asdict(self.params),
            "metrics": self.metrics,
            "objects": [
                _identity(o) for o in (*self.friction, *self.compensator, self.path, self.plant) if not _expressible(o)
            ],
            "nominal": None
            if self.nominal_friction is None
            else [dataclasses.asdict(n) for n in self.nominal_friction],
        }
        user_code = self._user_code()
        if user_code:  # only then: a scenario of the package's laws is keyed by its keys and params alone
            rest["user_code"] = user_code
        text = json.dumps({"keys": described, **rest}, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:24]

    def _user_code(self) -> dict[str, str]:
        """The source digest of each law, sensor model or estimator named by reference to the user's code: an
        edit of it is another run (its module's file; a helper module it imports is not read)."""
        names = [getattr(f, "name", "") for f in self.friction]
        names += [p for c in self.compensator for p in parts(c)]
        names += [n for c in self.params.axis_controllers for n in (c.sensors, c.velocity_estimator)]
        return {n: registry.source_digest(n) for n in names if registry.is_user_name(n)}

    @property
    def compensator_name(self) -> str:
        a, b = (c if isinstance(c, str) else c.name for c in self.compensator)
        return a if a == b else f"{a}/{b}"

    @property
    def duration(self) -> float:
        """The run's simulated time in s: ``duration_s``, or the path's default for this loop."""
        from xytable.sim.run_in import default_duration_s

        return default_duration_s(self.path, self.params) if self.duration_s is None else self.duration_s

    @property
    def weights_digest(self) -> str:
        """The network's digest, "" for a run without one: the file's, or the shipped one for nn by name."""
        if self.weights is not None:
            return self.weights.digest
        return _shipped_digest() if scenario_checks.uses_network(self) else ""

    @property
    def nominal_digest(self) -> str:
        return _file_digest(self.nominal_file)


def _expressible(obj: Any) -> bool:
    """Whether a scenario file's names give this object back as it is: a registered path of its class, a
    friction law that is the registry's with other parameters, a compensator that is the registry's own and
    adapts to no run (its name, read back, gives the same law), and a plant by name."""
    from xytable.control.compensators import COMPENSATORS

    if isinstance(obj, str):
        return True
    if isinstance(obj, Path):
        return obj.name in PATHS and type(obj) is PATHS.get(obj.name)
    if isinstance(obj, FrictionLaw):
        return obj.name in FRICTION_LAWS and FRICTION_LAWS.get(obj.name).with_params(obj.params) == obj
    if isinstance(obj, CompensatorLaw):
        return obj.name in COMPENSATORS and COMPENSATORS.get(obj.name) == obj and obj.for_run is None
    return False


def _identity(obj: Any) -> Any:
    """What an object is, for the digest: stable across processes (a kernel by its module and name)."""
    if isinstance(obj, FrictionLaw | CompensatorLaw):
        params = obj.params.digest if isinstance(obj.params, NNWeights) else repr(obj.params)
        return [type(obj).__name__, obj.name, obj.kernel.__module__, obj.kernel.__qualname__, params]
    if isinstance(obj, Path):
        return [type(obj).__module__, type(obj).__qualname__, repr(obj)]
    return [type(obj).__module__, type(obj).__qualname__, getattr(obj, "name", "")]


def _not_in_file(s: Scenario) -> list[str]:
    """What of ``s`` a scenario file cannot say."""
    out = [
        f"the {what} {o if isinstance(o, str) else o.name!r} given as an object of its own"
        for what, objs in (("friction law", s.friction), ("compensator", s.compensator), ("path", (s.path,)))
        for o in objs
        if not _expressible(o)
    ]
    if not isinstance(s.plant, str):
        out.append("a plant object (the file names the plant: mujoco or analytic)")
    if s.weights is not None and not s.weights_file:
        out.append("network weights not read from a file (compensator.weights names one)")
    if s.nominal_friction is not None and not s.nominal_file:
        out.append("a nominal friction not read from a file (compensator.nominal names one)")
    if dataclasses.replace(s.params, controller=Params().controller, controller_y=None) != Params():
        out.append("a machine other than Table 1's (params.table, params.motor)")
    return out


@functools.lru_cache(maxsize=1)
def _shipped_digest() -> str:
    return load_weights().digest


def _file_digest(file: str) -> str:
    if not file:
        return ""
    try:  # the file a weights or nominal key was read from: bounded as those are
        return hashlib.sha256(read_bytes(file, what="file", max_bytes=WEIGHTS_MAX_BYTES)).hexdigest()
    except InputError:
        return ""
