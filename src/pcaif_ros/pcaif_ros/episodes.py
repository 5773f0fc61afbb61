"""Episode bookkeeping shared by the nodes: the arm's announcement of an episode and the stamp
of each of its steps (step t is stamped stamp0 + t·dt: every node computes the same stamp), the
``episode/start`` request, the ``episode/cancel`` request, and the run identity that ties both to the runner that owns the nodes."""

from __future__ import annotations

import json
import re
from collections import deque
from dataclasses import asdict, dataclass

__all__ = ["EpisodeInfo", "StartRequest", "CancelRequest", "EpisodeStamps", "check_run_id"]

_RUN_ID = re.compile(r"[0-9A-Za-z_-]{1,64}")


def check_run_id(run_id: str) -> str:
    """A run id: empty (accept any runner) or 1..64 of [0-9A-Za-z_-]; ValueError otherwise."""
    if run_id and not _RUN_ID.fullmatch(run_id):
        raise ValueError(f"a run id is empty or 1..64 characters of [0-9A-Za-z_-], got {run_id!r}")
    return run_id


@dataclass(frozen=True)
class EpisodeInfo:
    episode: int
    letter: str
    steps: int
    stamp0_ns: int
    dt_ns: int
    run_id: str = ""  # the arm's run id ("" for an arm started without one)

    def stamp_of(self, t: int) -> int:
        return self.stamp0_ns + t * self.dt_ns

    def step_of(self, stamp: int) -> int | None:
        """The step a stamp belongs to, or None if it is not a stamp of this episode."""
        k, r = divmod(stamp - self.stamp0_ns, self.dt_ns)
        return int(k) if r == 0 and 0 <= k < self.steps else None

    @property
    def end_ns(self) -> int:
        return self.stamp_of(self.steps)

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> EpisodeInfo:
        try:
            d = json.loads(text)
            info = cls(episode=int(d["episode"]), letter=str(d["letter"]), steps=int(d["steps"]),
                       stamp0_ns=int(d["stamp0_ns"]), dt_ns=int(d["dt_ns"]),
                       run_id=check_run_id(str(d.get("run_id", ""))))
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise ValueError(f"malformed episode/begin message {text!r}: {exc}") from None
        if info.steps <= 0 or info.dt_ns <= 0 or info.stamp0_ns < 0 or info.episode < 0 or len(info.letter) != 1:
            raise ValueError(f"invalid episode/begin message {text!r}")
        return info


def _run_word(words: list[str], text: str, topic: str) -> str:
    """The run id of a request's ``run=ID`` word ("" without one); ValueError naming the problem."""
    runs = [w for w in words if w.startswith("run=")]
    if len(runs) > 1:
        raise ValueError(f"{topic}: more than one run id in {text!r}")
    run_id = check_run_id(runs[0][4:]) if runs else ""
    if runs and not run_id:
        raise ValueError(f"{topic}: empty run id in {text!r}")
    return run_id


def _index(word: str, what: str) -> int:
    try:
        value = int(word)
    except ValueError:
        raise ValueError(f"{what} must be an integer, got {word!r}") from None
    if value < 0:
        raise ValueError(f"{what} must be ≥ 0, got {value}")
    return value


@dataclass(frozen=True)
class StartRequest:
    """An ``episode/start`` request: ``"b"``, ``"b 4"`` (episode index 4, which seeds the
    perturbation), ``"b 4 run=<run id>"`` (from the runner whose nodes have that run id), with
    ``steps=N`` optionally (this episode's T instead of the arm's ``steps``)."""

    letter: str
    episode: int | None = None
    run_id: str = ""
    steps: int | None = None

    def to_text(self) -> str:
        parts = [self.letter] + ([str(self.episode)] if self.episode is not None else [])
        parts += [f"run={self.run_id}"] if self.run_id else []
        return " ".join(parts + ([f"steps={self.steps}"] if self.steps is not None else []))

    @classmethod
    def parse(cls, text: str) -> StartRequest:
        """Raises ValueError with the reason."""
        words = text.split()
        stepw = [w for w in words if w.startswith("steps=")]
        parts = [w for w in words if not w.startswith(("run=", "steps="))]
        if not parts or len(parts) > 2 or len(parts[0]) != 1 or len(stepw) > 1:
            raise ValueError("episode/start wants a letter, optionally an episode index, a run id and a number "
                             f"of steps ('b', 'b 4', 'b 4 run=ID' or 'b 4 run=ID steps=60'), got {text!r}")
        index = _index(parts[1], "episode index") if len(parts) == 2 else None
        steps = None
        if stepw:
            steps = _index(stepw[0][6:], "steps")
            if steps == 0:
                raise ValueError(f"steps must be > 0, got {text!r}")
        return cls(parts[0], index, _run_word(words, text, "episode/start"), steps)


@dataclass(frozen=True)
class CancelRequest:
    """An ``episode/cancel`` request: ``"4"`` or ``"4 run=<run id>"``: the arm aborts episode 4
    if it is the one running (reason: cancelled)."""

    episode: int
    run_id: str = ""

    def to_text(self) -> str:
        return " ".join([str(self.episode)] + ([f"run={self.run_id}"] if self.run_id else []))

    @classmethod
    def parse(cls, text: str) -> CancelRequest:
        """Raises ValueError with the reason."""
        words = text.split()
        parts = [w for w in words if not w.startswith("run=")]
        if len(parts) != 1:
            raise ValueError(f"episode/cancel wants an episode index and optionally a run id ('4' or '4 run=ID'), "
                             f"got {text!r}")
        return cls(_index(parts[0], "episode index"), _run_word(words, text, "episode/cancel"))


class EpisodeStamps:
    """Which stamps a node that waits for one step at a time (the arm, the PC-RNN nodes) may see.
    A stamp of a step of the current or a recent episode that is not the awaited one is *stale*
    (an aborted episode's leftovers, a late duplicate); any other stamp — off the episodes' grids,
    before the first episode, or a step the lockstep has not reached — cannot come from the
    graph's own publishers and is *foreign* (the node rejects and counts it)."""

    def __init__(self, keep: int = 64) -> None:
        self._past: deque[EpisodeInfo] = deque(maxlen=keep)

    def begin(self, info: EpisodeInfo) -> None:
        self._past.append(info)

    @property
    def last(self) -> EpisodeInfo | None:
        """The episode begun last, or None."""
        return self._past[-1] if self._past else None

    def foreign(self, stamp: int, current: EpisodeInfo | None, step: int) -> bool:
        """Whether ``stamp`` (not the awaited one, step ``step`` of ``current``) is foreign."""
        if current is not None:
            k = current.step_of(stamp)
            if k is not None:
                return k > step
        return not any(e.step_of(stamp) is not None for e in self._past)
