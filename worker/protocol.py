"""The wire format shared by the worker and the server: a run's settings and its episode records.

The server imports this module (and the world), never the learners. Records travel in batches in
a columnar binary form (``EpisodeBatch.to_bytes``: an uncompressed ``.npz``) because a
25,000-iteration log holds millions of floats; JSON (``EpisodeRecord.to_json``) is for
single records, NDJSON export and humans.
"""

from __future__ import annotations

import io
import json
import math
import re
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from functools import cache
from typing import Any, ClassVar, Literal, get_args

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from worker import __version__
from worker.plugins import registry
from worker.plugins.declarations import RecordField, WorldShape
from worker.settings import DEFAULT_WORLD, MAX_SPACES, RunSettings, run_shape

# A record's strategy and exploration; in a batch, each is coded by its index in these tuples.
Strategy = Literal["random", "policy", "procedure"]
STRATEGIES: tuple[Strategy, ...] = get_args(Strategy)
Exploration = Literal["random", "local"]
EXPLORATIONS: tuple[Exploration, ...] = get_args(Exploration)

PROTOCOL_VERSION = 3
"""The worker API's version, sent by a worker when it claims (``ClaimRequest.protocol``).

The server hands runs only to a worker of its own version: a worker of another version would
reject the run's settings or send what the server refuses. A claim without a version is
protocol 1's, whose workers sent none; 2 checks every stored iteration, width and number, bounds
the runs per worker name, and lets a new attempt resume from a kept prefix of the log
(``resume_from``); 3's claim says what the worker can run (its plugins and their versions, its
CPU model), and the server hands it only runs of a world and learner it has at the runs'
versions.
"""


@dataclass(frozen=True, init=False)
class ProcedureRecord:
    """A procedure as executed: its two spaces, the subtasks drawn or optimized (``target_*``)
    and the subtasks after refinement (``refined_*``: the outcomes of the two chosen entries)."""

    space_a: int
    space_b: int
    target_a: tuple[float, ...]
    target_b: tuple[float, ...]
    refined_a: tuple[float, ...]
    refined_b: tuple[float, ...]

    def __init__(
        self,
        space_a: int,
        space_b: int,
        target_a: tuple[float, ...],
        target_b: tuple[float, ...],
        refined_a: tuple[float, ...],
        refined_b: tuple[float, ...],
    ) -> None:
        # The instance's dict written directly (see EpisodeRecord.__init__).
        d = self.__dict__
        d["space_a"] = space_a
        d["space_b"] = space_b
        d["target_a"] = target_a
        d["target_b"] = target_b
        d["refined_a"] = refined_a
        d["refined_b"] = refined_b


@dataclass(frozen=True, init=False)
class EpisodeRecord:
    """One iteration of a learner: what it chose, what it executed, what each primitive reached.

    ``outcomes`` is ``(n, total_dim)`` of the run's world, its spaces side by side
    (``worker.plugins.spaces``), NaN where a space was not reached; ``policy`` is
    ``(n, policy.size)``. ``fields`` holds the values of the learner's declared record fields
    (``LearnerDeclaration.record_fields``), each of its field's ``tail`` shape: none for the
    paper's learners.
    """

    iteration: int
    strategy: Strategy
    mode: int | None
    goal_space: int | None
    goal: tuple[float, ...] | None
    exploration: Exploration | None
    procedure: ProcedureRecord | None
    policy: np.ndarray
    outcomes: np.ndarray
    fields: Mapping[str, np.ndarray | tuple[Any, ...] | float | int] = field(default_factory=dict)

    def __init__(
        self,
        iteration: int,
        strategy: Strategy,
        mode: int | None,
        goal_space: int | None,
        goal: tuple[float, ...] | None,
        exploration: Exploration | None,
        procedure: ProcedureRecord | None,
        policy: np.ndarray,
        outcomes: np.ndarray,
        fields: Mapping[str, np.ndarray | tuple[Any, ...] | float | int] | None = None,
    ) -> None:
        # The fields written into the instance's dict directly: a frozen dataclass's generated
        # __init__ sets each through object.__setattr__, at twice the cost, and a learner makes
        # a record every iteration. Still frozen: attributes cannot be set after.
        d = self.__dict__
        d["iteration"] = iteration
        d["strategy"] = strategy
        d["mode"] = mode
        d["goal_space"] = goal_space
        d["goal"] = goal
        d["exploration"] = exploration
        d["procedure"] = procedure
        d["policy"] = policy
        d["outcomes"] = outcomes
        d["fields"] = {} if fields is None else fields

    @property
    def size(self) -> int:
        return int(self.policy.shape[0])

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict; unreached components are ``null``."""
        proc = None
        if self.procedure is not None:
            p = self.procedure
            proc = {
                "space_a": p.space_a,
                "space_b": p.space_b,
                "target_a": list(p.target_a),
                "target_b": list(p.target_b),
                "refined_a": list(p.refined_a),
                "refined_b": list(p.refined_b),
            }
        out: dict[str, Any] = {
            "iteration": self.iteration,
            "strategy": self.strategy,
            "mode": self.mode,
            "goal_space": self.goal_space,
            "goal": None if self.goal is None else list(self.goal),
            "exploration": self.exploration,
            "procedure": proc,
            "policy": self.policy.tolist(),
            "outcomes": [[None if np.isnan(v) else float(v) for v in row] for row in self.outcomes],
        }
        if self.fields:
            out["fields"] = {k: field_json(v) for k, v in self.fields.items()}
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> EpisodeRecord:
        proc = data.get("procedure")
        return cls(
            iteration=int(data["iteration"]),
            strategy=data["strategy"],
            mode=data.get("mode"),
            goal_space=data.get("goal_space"),
            goal=None if data.get("goal") is None else tuple(data["goal"]),
            exploration=data.get("exploration"),
            procedure=None
            if proc is None
            else ProcedureRecord(
                proc["space_a"],
                proc["space_b"],
                tuple(proc["target_a"]),
                tuple(proc["target_b"]),
                tuple(proc["refined_a"]),
                tuple(proc["refined_b"]),
            ),
            policy=np.asarray(data["policy"], dtype=float),
            outcomes=np.array(
                [[np.nan if v is None else v for v in row] for row in data["outcomes"]],
                dtype=float,
            ),
            fields={k: _from_field_json(v) for k, v in (data.get("fields") or {}).items()},
        )


def field_json(value: Any) -> Any:
    """A record field's value as JSON data: nested lists, ``null`` for NaN (never a bare NaN)."""
    data = np.asarray(value).tolist()

    def clean(v: Any) -> Any:
        if isinstance(v, list):
            return [clean(x) for x in v]
        if isinstance(v, float) and math.isnan(v):
            return None
        return v

    return clean(data)


def _from_field_json(value: Any) -> np.ndarray:
    def back(v: Any) -> Any:
        if isinstance(v, list):
            return [back(x) for x in v]
        return np.nan if v is None else v

    return np.asarray(back(value))


def _unpad(row: np.ndarray) -> tuple[float, ...]:
    return tuple(float(v) for v in row[~np.isnan(row)])


# A core field's trailing shape names its widths by what sizes them in the run's layout
# (``BatchLayout``): "policy" (a primitive's parameters), "outcomes" (the world's total_dim),
# "goal" (its widest space); an integer is fixed.
Tail = tuple[int | str, ...]


def _layout(dtype: str, tail: Tail = (), *, per_primitive: bool = False) -> dict[str, Any]:
    """A batch field's layout, what ``from_records`` makes and ``check`` demands: the first
    dimension is m (records), or the number of primitives for a ``per_primitive`` field;
    ``tail`` is the trailing shape, its named widths the run's (``BatchLayout.members``)."""
    return {"dtype": dtype, "tail": tail, "per_primitive": per_primitive}


EXTRA_PREFIX = "x."
"""A learner's record field ``f`` travels as the batch member ``x.f.npy``, after the core ones."""
FIELD_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,39}$")
FIELD_DTYPES = frozenset(
    ["bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "float32", "float64"]
)
MAX_FIELD_ITEMS = 4096  # the most numbers a record field holds a record


@dataclass(frozen=True)
class BatchLayout:
    """What a run's batches hold: its world's widths and its learner's record fields.

    Everything that reads or checks a batch takes the run's layout (``layout_of(settings)``);
    a caller that names none gets the default world's with no record fields, the paper's
    batches (``default_layout``).
    """

    policy_width: int
    total_dim: int
    goal_width: int
    n_spaces: int
    record_fields: tuple[RecordField, ...] = ()

    def __post_init__(self) -> None:
        if min(self.policy_width, self.total_dim, self.goal_width, self.n_spaces) < 1:
            raise ValueError(f"batch layout: widths must be positive ({self})")
        if self.n_spaces > MAX_SPACES:
            raise ValueError(f"batch layout: at most {MAX_SPACES} spaces, not {self.n_spaces}")
        seen: set[str] = set()
        for rf in self.record_fields:
            if not FIELD_NAME.match(rf.name) or rf.name in seen:
                raise ValueError(
                    f"record field {rf.name!r}: a name of 1-40 letters, digits or _ (a letter "
                    "first), each once"
                )
            seen.add(rf.name)
            if rf.dtype not in FIELD_DTYPES:
                raise ValueError(
                    f"record field {rf.name}: dtype {rf.dtype!r} is not one of "
                    f"{', '.join(sorted(FIELD_DTYPES))}"
                )
            if any(n < 1 for n in rf.tail) or math.prod(rf.tail) > MAX_FIELD_ITEMS:
                raise ValueError(
                    f"record field {rf.name}: tail {rf.tail} must be positive sizes of at most "
                    f"{MAX_FIELD_ITEMS} numbers"
                )

    @classmethod
    def of(cls, shape: WorldShape, record_fields: Sequence[RecordField] = ()) -> BatchLayout:
        """The layout of a world's shape and a learner's record fields."""
        return cls(
            policy_width=shape.policy.size,
            total_dim=shape.total_dim,
            goal_width=shape.goal_width,
            n_spaces=shape.n_spaces,
            record_fields=tuple(record_fields),
        )

    @property
    def field_names(self) -> tuple[str, ...]:
        return tuple(rf.name for rf in self.record_fields)

    def width(self, name: str) -> int:
        return {"policy": self.policy_width, "outcomes": self.total_dim, "goal": self.goal_width}[
            name
        ]

    def members(self) -> dict[str, tuple[str, tuple[int, ...]]]:
        """Each member's (dtype, trailing shape) in order: the core fields, then the record
        fields (``x.<name>``): what ``to_bytes`` writes and the server demands."""
        out = {
            f: (dtype, tuple(self.width(t) if isinstance(t, str) else t for t in tail))
            for f, (dtype, tail) in BATCH_LAYOUT.items()
        }
        for rf in self.record_fields:
            out[EXTRA_PREFIX + rf.name] = (rf.dtype, tuple(rf.tail))
        return out


@cache
def default_layout() -> BatchLayout:
    """The default world's layout at its default settings, with no record fields: the batches
    of the paper's learners in the paper's arm (a call naming no layout)."""
    world = registry.world(DEFAULT_WORLD)
    return BatchLayout.of(world.shape(world.settings()))


def layout_of(settings: RunSettings) -> BatchLayout:
    """A run's layout: its world's shape (``run_shape``) and its learner's record fields."""
    shape = run_shape(settings)
    return BatchLayout.of(shape, settings.learner_plugin().fields_for(settings.learner, shape))


LayoutLike = BatchLayout | WorldShape | None


def as_layout(layout: LayoutLike, record_fields: Sequence[RecordField] = ()) -> BatchLayout:
    """A ``BatchLayout`` from a layout, a world's shape (with ``record_fields``) or None (the
    default world's)."""
    if isinstance(layout, BatchLayout):
        return layout
    if isinstance(layout, WorldShape):
        return BatchLayout.of(layout, record_fields)
    base = default_layout()
    if not record_fields:
        return base
    return BatchLayout(
        base.policy_width, base.total_dim, base.goal_width, base.n_spaces, tuple(record_fields)
    )


NPY_MAX_HEADER = 10_000  # numpy's own bound on an ``.npy`` header (``max_header_size``)


@dataclass(frozen=True)
class Declared:
    """What a batch's ``.npy`` member says of its array, read from its header alone."""

    dtype: str
    shape: tuple[int, ...]


def declared_arrays(data: bytes, layout: LayoutLike = None) -> dict[str, Declared]:
    """Each member's dtype and shape, from the ``.npy`` headers only: nothing is allocated.

    The members must be exactly the layout's (``BatchLayout.members``: the core fields, then
    the learner's record fields as ``x.<name>``), keyed by name without ``.npy``.
    ``to_bytes`` writes a plain (stored) ``np.savez``; a compressed member is refused, since its
    declared size is not bounded by the bytes sent (a 1 MB deflated member can declare 1 GB).
    A stored member's data must be exactly its declared shape's bytes, so loading the batch
    afterwards allocates no more than the body holds. Raises ``ValueError`` naming the member.
    """
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
        members = archive.infolist()
    except Exception as exc:  # zip and format errors all mean a malformed batch
        raise ValueError(f"episode batch: not a valid batch ({exc})") from None
    want = {f"{f}.npy": f for f in as_layout(layout).members()}
    names = [m.filename for m in members]
    extra = [n for n in names if n not in want]
    missing = [n for n in want if n not in names]
    if extra or missing or len(names) != len(set(names)):
        raise ValueError(
            "episode batch: members must be exactly "
            f"{', '.join(want)} (missing: {', '.join(missing) or 'none'}; other: "
            f"{', '.join(repr(n)[:40] for n in extra[:5]) or 'none'})"
        )
    out: dict[str, Declared] = {}
    for member in members:
        name = want[member.filename]
        if member.compress_type != zipfile.ZIP_STORED:
            raise ValueError(
                f"episode batch: member {member.filename} is compressed (zip method "
                f"{member.compress_type}): a batch is a plain np.savez, its members stored"
            )
        if member.file_size != member.compress_size or member.file_size > len(data):
            raise ValueError(
                f"episode batch: member {member.filename} declares {member.file_size} bytes, "
                "more than the batch holds"
            )
        try:
            with archive.open(member) as fp:
                version = np.lib.format.read_magic(fp)
                if version == (1, 0):
                    header = np.lib.format.read_array_header_1_0(fp, NPY_MAX_HEADER)
                elif version == (2, 0):
                    header = np.lib.format.read_array_header_2_0(fp, NPY_MAX_HEADER)
                else:
                    raise ValueError(f"npy format version {version} is not 1.0 or 2.0")
                start = fp.tell()
        except Exception as exc:  # a bad local header, magic or header dict alike
            raise ValueError(
                f"episode batch: member {member.filename} has no valid .npy header ({exc})"
            ) from None
        shape, _fortran, dtype = header
        if any(n < 0 for n in shape):
            raise ValueError(f"episode batch: field {name} declares shape {tuple(shape)}")
        if dtype.hasobject:
            raise ValueError(f"episode batch: field {name} holds Python objects")
        size = math.prod(shape) * dtype.itemsize
        if start + size != member.file_size:
            raise ValueError(
                f"episode batch: field {name} declares shape {tuple(shape)} of {dtype} "
                f"({size} bytes) but its member holds {member.file_size - start}"
            )
        out[name] = Declared(str(dtype), tuple(int(n) for n in shape))
    return out


@dataclass(frozen=True)
class EpisodeBatch:
    """Consecutive episode records in columns: the unit a worker uploads and the server stores.

    ``sizes[i]`` primitives of record ``i`` occupy rows ``offsets[i]:offsets[i+1]`` of
    ``policies`` and ``outcomes``. Codes: strategy and exploration index ``STRATEGIES`` and
    ``EXPLORATIONS`` (-1: none); mode, goal_space, space_a/b are -1 where absent. The widths are
    the run's (``BatchLayout``). ``extra`` holds the learner's record fields by name, a row a
    record, in its declaration's order; empty for the paper's learners, whose batches and
    digests are the core fields alone.
    """

    # The fields in their order: the order of the arrays, and of the digest (which must stay).
    iteration: np.ndarray = field(metadata=_layout("int64"))
    strategy: np.ndarray = field(metadata=_layout("int8"))
    mode: np.ndarray = field(metadata=_layout("int8"))
    goal_space: np.ndarray = field(metadata=_layout("int8"))
    goal: np.ndarray = field(metadata=_layout("float64", ("goal",)))  # NaN-padded
    exploration: np.ndarray = field(metadata=_layout("int8"))
    proc_spaces: np.ndarray = field(metadata=_layout("int8", (2,)))
    # target_a, target_b, refined_a, refined_b
    proc_subtasks: np.ndarray = field(metadata=_layout("float64", (4, "goal")))
    sizes: np.ndarray = field(metadata=_layout("int16"))
    # (sum sizes, policy width) and (sum sizes, total_dim)
    policies: np.ndarray = field(metadata=_layout("float64", ("policy",), per_primitive=True))
    outcomes: np.ndarray = field(metadata=_layout("float64", ("outcomes",), per_primitive=True))
    extra: Mapping[str, np.ndarray] = field(default_factory=dict, metadata={"core": False})

    FIELDS: ClassVar[tuple[str, ...]]  # every core field's name, in order (set below the class)
    RECORD_FIELDS: ClassVar[tuple[str, ...]]  # those with a row per record
    PRIMITIVE_FIELDS: ClassVar[tuple[str, ...]]  # those with a row per primitive

    def __len__(self) -> int:
        return int(self.iteration.shape[0])

    @property
    def offsets(self) -> np.ndarray:
        return np.concatenate(([0], np.cumsum(self.sizes, dtype=np.int64)))

    @classmethod
    def from_records(
        cls,
        records: list[EpisodeRecord],
        shape: LayoutLike = None,
        record_fields: Sequence[RecordField] = (),
    ) -> EpisodeBatch:
        """Records in columns, of the run's widths (``shape``: its ``WorldShape`` with the
        learner's ``record_fields``, or its ``BatchLayout``; None: the default world's).

        Each record carries exactly the declared record fields (``ValueError`` otherwise)."""
        layout = as_layout(shape, record_fields)
        gw = layout.goal_width
        m = len(records)
        proc_spaces = np.full((m, 2), -1, dtype=np.int8)
        proc_subtasks = np.full((m, 4, gw), np.nan)  # NaN-padded, written in place
        goal = np.full((m, gw), np.nan)
        for i, r in enumerate(records):
            if r.goal is not None:
                goal[i, : len(r.goal)] = r.goal
            if r.procedure is not None:
                p = r.procedure
                proc_spaces[i] = (p.space_a, p.space_b)
                row = proc_subtasks[i]
                for j, v in enumerate((p.target_a, p.target_b, p.refined_a, p.refined_b)):
                    row[j, : len(v)] = v
        return cls(
            iteration=np.array([r.iteration for r in records], dtype=np.int64),
            strategy=np.array([STRATEGIES.index(r.strategy) for r in records], dtype=np.int8),
            mode=np.array([-1 if r.mode is None else r.mode for r in records], dtype=np.int8),
            goal_space=np.array(
                [-1 if r.goal_space is None else r.goal_space for r in records], dtype=np.int8
            ),
            goal=goal,
            exploration=np.array(
                [
                    -1 if r.exploration is None else EXPLORATIONS.index(r.exploration)
                    for r in records
                ],
                dtype=np.int8,
            ),
            proc_spaces=proc_spaces,
            proc_subtasks=proc_subtasks,
            sizes=np.array([r.size for r in records], dtype=np.int16),
            policies=np.concatenate([r.policy for r in records])
            if records
            else np.empty((0, layout.policy_width)),
            outcomes=np.concatenate([r.outcomes for r in records])
            if records
            else np.empty((0, layout.total_dim)),
            extra=_record_fields(records, layout.record_fields),
        )

    def records(self) -> list[EpisodeRecord]:
        off = self.offsets
        out = []
        for i in range(len(self)):
            sa, sb = (int(v) for v in self.proc_spaces[i])
            proc = None
            if sa >= 0:
                sub = self.proc_subtasks[i]
                proc = ProcedureRecord(sa, sb, *(_unpad(sub[j]) for j in range(4)))
            out.append(
                EpisodeRecord(
                    iteration=int(self.iteration[i]),
                    strategy=STRATEGIES[self.strategy[i]],
                    mode=None if self.mode[i] < 0 else int(self.mode[i]),
                    goal_space=None if self.goal_space[i] < 0 else int(self.goal_space[i]),
                    goal=None if self.goal_space[i] < 0 else _unpad(self.goal[i]),
                    exploration=None
                    if self.exploration[i] < 0
                    else EXPLORATIONS[self.exploration[i]],
                    procedure=proc,
                    policy=self.policies[off[i] : off[i + 1]],
                    outcomes=self.outcomes[off[i] : off[i + 1]],
                    fields={k: np.asarray(a[i]) for k, a in self.extra.items()},
                )
            )
        return out

    def layout(self, n_spaces: int = MAX_SPACES) -> BatchLayout:
        """The layout the batch's own arrays describe (widths read off them; space codes up to
        ``n_spaces``): what a batch read without its run's layout is checked against."""

        def width(a: Any, axis: int) -> int:
            shape = getattr(a, "shape", ())
            return int(shape[axis]) if len(shape) > axis and shape[axis] > 0 else 1

        return BatchLayout(
            policy_width=width(self.policies, 1),
            total_dim=width(self.outcomes, 1),
            goal_width=width(self.goal, 1),
            n_spaces=n_spaces,
            record_fields=tuple(
                RecordField(k, str(getattr(a, "dtype", "")), tuple(getattr(a, "shape", (0,))[1:]))
                for k, a in self.extra.items()
            ),
        )

    def part(self, start: int, stop: int) -> EpisodeBatch:
        """Records ``start:stop`` (a new attempt keeping, or skipping, part of a batch)."""
        m = len(self)
        start, stop = max(0, min(start, m)), max(0, min(stop, m))
        stop = max(start, stop)
        off = self.offsets
        lo, hi = int(off[start]), int(off[stop])
        arrays: dict[str, Any] = {
            f: getattr(self, f)[lo:hi]
            if f in self.PRIMITIVE_FIELDS
            else getattr(self, f)[start:stop]
            for f in self.FIELDS
        }
        return type(self)(**arrays, extra={k: a[start:stop] for k, a in self.extra.items()})

    @classmethod
    def concatenate(cls, batches: list[EpisodeBatch], shape: LayoutLike = None) -> EpisodeBatch:
        """The batches one after another (of one run: the same widths and record fields);
        none gives the empty batch of ``shape``'s layout."""
        if not batches:
            return cls.from_records([], as_layout(shape))
        names = list(batches[0].extra)
        if any(list(b.extra) != names for b in batches):
            raise ValueError("episode batch: batches with different record fields")
        arrays: dict[str, Any] = {
            f: np.concatenate([getattr(b, f) for b in batches]) for f in cls.FIELDS
        }
        arrays["extra"] = {k: np.concatenate([b.extra[k] for b in batches]) for k in names}
        return cls(**arrays)

    def to_bytes(self) -> bytes:
        buf = io.BytesIO()
        arrays = {f: getattr(self, f) for f in self.FIELDS}
        arrays.update({EXTRA_PREFIX + k: a for k, a in self.extra.items()})
        np.savez(buf, **arrays)
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes, layout: LayoutLike = None) -> EpisodeBatch:
        """Parse a batch and check it against ``layout`` (the run's); raises ``ValueError`` if
        it is not a well-formed batch of it. Without a layout the batch is read as it describes
        itself (any widths, its ``x.*`` members as record fields) and checked for consistency:
        what a stored batch, checked against its run when it was stored, is read with."""
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as z:
                arrays = {f: z[f] for f in cls.FIELDS}
                extra = {
                    n[len(EXTRA_PREFIX) :]: z[n] for n in z.files if n.startswith(EXTRA_PREFIX)
                }
                others = [n for n in z.files if n not in arrays and not n.startswith(EXTRA_PREFIX)]
        except Exception as exc:  # zip, key and format errors all mean a malformed batch
            raise ValueError(f"episode batch: not a valid batch ({exc})") from None
        if others:
            raise ValueError(f"episode batch: unknown members {', '.join(others[:5])}")
        batch = cls(**arrays, extra=extra)
        batch.check(batch.layout() if layout is None else layout)
        return batch

    def check(self, layout: LayoutLike = None) -> None:
        """Raise ``ValueError`` unless every array has the layout (the run's; None: the default
        world's) and the codes their range (what ``records()``, the exports and the dashboard
        rely on)."""
        lay = as_layout(layout)
        names = lay.field_names
        if tuple(self.extra) != names:
            raise ValueError(
                f"episode batch: record fields must be {', '.join(names) or 'none'}, not "
                f"{', '.join(self.extra) or 'none'}"
            )
        for f, (dtype, tail) in lay.members().items():
            a = self.extra[f[len(EXTRA_PREFIX) :]] if f not in self.FIELDS else getattr(self, f)
            if not isinstance(a, np.ndarray) or str(a.dtype) != dtype:
                got = getattr(a, "dtype", type(a).__name__)
                raise ValueError(f"episode batch: field {f} must be {dtype}, not {got}")
            if a.ndim != 1 + len(tail) or any(
                t != n for t, n in zip(tail, a.shape[1:], strict=True)
            ):
                want = ", ".join(["n", *(str(t) for t in tail)])
                raise ValueError(f"episode batch: field {f} has shape {a.shape}, not ({want})")
        m = len(self)
        rows = {f: getattr(self, f).shape[0] for f in self.RECORD_FIELDS}
        rows.update({EXTRA_PREFIX + k: a.shape[0] for k, a in self.extra.items()})
        for f, n in rows.items():
            if n != m:
                raise ValueError(f"episode batch: field {f} has {n} rows, not {m}")
        if (self.sizes < 1).any():
            raise ValueError("episode batch: a record has no primitive")
        total = int(self.sizes.astype(np.int64).sum())
        if self.policies.shape[0] != total or self.outcomes.shape[0] != total:
            raise ValueError("episode batch: policies/outcomes rows do not match the sizes")
        codes = {
            "strategy": (0, len(STRATEGIES)),
            "exploration": (-1, len(EXPLORATIONS)),
            "mode": (-1, 127),
            "goal_space": (-1, lay.n_spaces),
            "proc_spaces": (-1, lay.n_spaces),
        }
        for f, (lo, hi) in codes.items():
            a = getattr(self, f)
            if a.size and (a.min() < lo or a.max() >= hi):
                raise ValueError(f"episode batch: field {f} has codes outside {lo}..{hi - 1}")
        if m and self.iteration.min() < 0:
            raise ValueError("episode batch: field iteration has negative values")

    def digest(self) -> str:
        """A content hash: the same records give the same digest (re-sent uploads, determinism).

        The core fields in their order, then the record fields by name, only when there are
        any: a batch of the paper's learners hashes as its core fields alone."""
        import hashlib

        h = hashlib.sha256()
        named = [(f, getattr(self, f)) for f in self.FIELDS]
        named += [(EXTRA_PREFIX + k, self.extra[k]) for k in sorted(self.extra)]
        for f, arr in named:
            a = np.ascontiguousarray(arr)
            h.update(f.encode())
            h.update(str(a.dtype).encode())
            h.update(str(a.shape).encode())
            h.update(a.tobytes())
        return h.hexdigest()


def _record_fields(
    records: list[EpisodeRecord], declared: tuple[RecordField, ...]
) -> dict[str, np.ndarray]:
    """The declared record fields' columns; a record with other fields, or missing one, is a
    ``ValueError`` naming it."""
    names = [rf.name for rf in declared]
    for r in records:
        if sorted(r.fields) != sorted(names):
            raise ValueError(
                f"episode record {r.iteration}: fields {sorted(r.fields)}, but the learner "
                f"declares {names}"
            )
    out: dict[str, np.ndarray] = {}
    for rf in declared:
        column = np.empty((len(records), *rf.tail), dtype=rf.dtype)
        for i, r in enumerate(records):
            value = np.asarray(r.fields[rf.name])
            if value.shape != tuple(rf.tail):
                raise ValueError(
                    f"episode record {r.iteration}: field {rf.name} has shape {value.shape}, "
                    f"not {tuple(rf.tail)}"
                )
            column[i] = value
        out[rf.name] = column
    return out


_CORE = [f for f in fields(EpisodeBatch) if f.metadata.get("core", True)]
EpisodeBatch.FIELDS = tuple(f.name for f in _CORE)
EpisodeBatch.RECORD_FIELDS = tuple(f.name for f in _CORE if not f.metadata["per_primitive"])
EpisodeBatch.PRIMITIVE_FIELDS = tuple(f.name for f in _CORE if f.metadata["per_primitive"])
# Each core field's (dtype, trailing shape), in order, its widths named (``BatchLayout``).
BATCH_LAYOUT: dict[str, tuple[str, Tail]] = {
    f.name: (f.metadata["dtype"], f.metadata["tail"]) for f in _CORE
}


class PlatformInfo(BaseModel):
    """What a run ran on (``worker.platform_info.collect``): short strings, kept with the run so
    that a difference between two runs can be traced to a machine or a library version."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    cpu: str = Field("", max_length=200, description="CPU model name")
    cpu_flags: str = Field("", max_length=200, description="SIMD extensions present")
    machine: str = Field("", max_length=200)
    platform: str = Field("", max_length=200, description="OS, kernel and libc")
    python: str = Field("", max_length=200)
    package: str = Field("", max_length=200, description="impb-lab's version")
    numpy: str = Field("", max_length=200)
    numpy_simd: str = Field("", max_length=200, description="numpy's active dispatch targets")
    numba: str = Field("", max_length=200)
    numba_cpu: str = Field("", max_length=200, description="numba's target CPU")
    llvmlite: str = Field("", max_length=200)
    scipy: str = Field("", max_length=200)
    openblas: str = Field("", max_length=200, description="version and kernel set in use")
    libc: str = Field("", max_length=200)


def settings_json(settings: RunSettings) -> str:
    return json.dumps(settings.model_dump(mode="json"), sort_keys=True)


def stored_settings(data: Any) -> Any:
    """Settings JSON read back from what a run left (a result directory's ``settings.json``), as
    the run meant it: its learner's declaration reads a section that predates a setting (the
    paper's learners: without ``progress``, a run of the ``memory`` measure, while a new request
    without it gets the default; docs/progress.md). Likewise an ``evaluation`` section without
    ``analysis_gammas`` was analysed at ``learner.gamma`` alone: no further reading. The
    database's rows say both themselves (migration 0008)."""
    if not isinstance(data, dict):
        return data
    new = dict(data)
    learner = data.get("learner", {})
    name = data.get("algorithm")
    decl = registry.learners().get(name) if isinstance(name, str) else None
    if isinstance(learner, dict) and decl is not None and decl.stored is not None:
        new["learner"] = decl.stored(learner)
    evaluation = data.get("evaluation", {})
    if isinstance(evaluation, dict) and "analysis_gammas" not in evaluation:
        new["evaluation"] = {**evaluation, "analysis_gammas": []}
    return new


PACKAGE_VERSION = __version__
