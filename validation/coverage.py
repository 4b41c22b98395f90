"""Coverage: which engines were compared on which quantity, and what the verdict makes of it.

Engines agreeing proves something only about the engines that took part. A run therefore
records, besides its comparisons, the engines it was asked to compare (``requested``), the
engines each quantity was actually compared between (``compared``), and every gap: an engine
that refused the file, or raised computing a quantity, with the reason (``gaps``).

A run is *complete* when every requested engine was compared on every quantity it computes (its
registry entry, :mod:`zrp.validation.registry`) and at least two engines were compared on each.
Otherwise its verdict is ``"incomplete"`` (``zrp validate`` exits 3), whatever the comparisons
that did run say, unless they disagree (exit 1). A gap the
user knows of can be accepted with ``--allow-missing ENGINE`` (``allowed``): it is still stated
on the terminal and in the report, but no longer makes the run incomplete. Fewer than two
engines on a quantity is never accepted: nothing was compared.

>>> c = Coverage(requested=("zrp[a]", "mujoco[a]"), compared={"mass_matrix": ("zrp[a]",)},
...              gaps=(Gap("mujoco[a]", ("mass_matrix",), "MuJoCo refuses a.urdf: bad"),))
>>> for line in c.problems():
...     print(line)
mujoco[a] was not compared on any quantity: MuJoCo refuses a.urdf: bad
only 1 engine compared on mass_matrix (zrp[a]): at least two are needed
>>> c.allow(["mujoco"]).problems()
['only 1 engine compared on mass_matrix (zrp[a]): at least two are needed']
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, replace

#: the verdicts of a run and the exit status of each (every command uses the same codes)
EXIT_CODES = {"agree": 0, "disagree": 1, "incomplete": 3}


def engine_kind(name: str) -> str:
    """``"mujoco[a.urdf]"`` -> ``"mujoco"``."""
    return name.split("[", 1)[0]


@dataclass(frozen=True)
class Gap:
    """An engine left out of some quantities' comparisons, and why.

    Attributes:
        engine: the engine's name, e.g. ``"mujoco[anymal.urdf]"``.
        quantities: the quantities it was not compared on.
        reason: one line: the library's refusal or the error it raised.
        allowed: accepted by ``--allow-missing``.
    """

    engine: str
    quantities: tuple[str, ...]
    reason: str
    allowed: bool = False

    def describe(self, every: Iterable[str] = ()) -> str:
        """``"<engine> was not compared on <quantities>: <reason>"``."""
        every = tuple(every)
        on = ("any quantity" if not every or set(every) <= set(self.quantities)
              else ", ".join(self.quantities))
        return f"{self.engine} was not compared on {on}: {self.reason}"

    def to_dict(self) -> dict:
        return {"engine": self.engine, "quantities": list(self.quantities),
                "reason": self.reason, "allowed": self.allowed}

    @classmethod
    def from_dict(cls, d: dict) -> Gap:
        return cls(d["engine"], tuple(d["quantities"]), d["reason"], bool(d["allowed"]))


@dataclass(frozen=True)
class Coverage:
    """What a run compared (see the module docstring). Empty: a run recorded without it, whose
    coverage is then read off its comparisons (:meth:`problems`).

    Attributes:
        requested: the engines the run was asked to compare.
        compared: quantity -> the engines compared on it (those that computed it).
        gaps: the engines left out, per quantity, with the reason.
        allowed: the ``--allow-missing`` arguments (engine kinds or engine names).
    """

    requested: tuple[str, ...] = ()
    compared: dict[str, tuple[str, ...]] = field(default_factory=dict)
    gaps: tuple[Gap, ...] = ()
    allowed: tuple[str, ...] = ()

    def allow(self, engines: Iterable[str]) -> Coverage:
        """The same coverage with the gaps of ``engines`` (kinds such as ``"mujoco"``, or full
        engine names) accepted."""
        allowed = tuple(dict.fromkeys((*self.allowed, *engines)))
        gaps = tuple(replace(g, allowed=g.allowed or g.engine in allowed
                             or engine_kind(g.engine) in allowed) for g in self.gaps)
        return replace(self, gaps=gaps, allowed=allowed)

    def problems(self, comparisons: Iterable = ()) -> list[str]:
        """Why the run is incomplete, one line each (empty: complete).

        Args:
            comparisons: the run's comparisons, read when the coverage is empty (a run recorded
                before coverage was): each of their quantities then needs two engines.
        """
        compared = dict(self.compared)
        if not compared:
            for c in comparisons:
                seen = compared.setdefault(c.quantity, ())
                compared[c.quantity] = tuple(dict.fromkeys((*seen, c.engine_a, c.engine_b)))
            if not compared:
                return ["no quantity was compared"]
        out = [g.describe(compared) for g in self.gaps if not g.allowed]
        few = {}
        for q, engines in compared.items():
            if len(engines) < 2:
                few.setdefault(engines, []).append(q)
        for engines, qs in few.items():
            k = len(engines)
            out.append(f"only {k} engine{'' if k == 1 else 's'} compared on {', '.join(qs)}"
                       + (f" ({', '.join(engines)})" if engines else "")
                       + ": at least two are needed")
        return out

    def accepted(self) -> list[str]:
        """The gaps accepted with ``--allow-missing``, one line each."""
        return [g.describe(self.compared) + " (accepted: --allow-missing)"
                for g in self.gaps if g.allowed]

    def restrict(self, engines: Iterable[str]) -> Coverage:
        """The coverage of some of the run's engines (one model's page)."""
        keep = set(engines)
        return replace(
            self, requested=tuple(e for e in self.requested if e in keep),
            compared={q: tuple(e for e in es if e in keep) for q, es in self.compared.items()},
            gaps=tuple(g for g in self.gaps if g.engine in keep))

    def to_dict(self) -> dict:
        return {"requested": list(self.requested),
                "compared": {q: list(es) for q, es in self.compared.items()},
                "gaps": [g.to_dict() for g in self.gaps], "allowed": list(self.allowed)}

    @classmethod
    def from_dict(cls, d: dict | None) -> Coverage:
        if not d:
            return cls()
        return cls(tuple(d["requested"]), {q: tuple(es) for q, es in d["compared"].items()},
                   tuple(Gap.from_dict(g) for g in d["gaps"]), tuple(d["allowed"]))


def coverage_of(expected: dict[str, Iterable[str]], quantities: Iterable[str], computed: dict,
                reasons: dict[tuple[str, str | None], str],
                allowed: Iterable[str] = ()) -> Coverage:
    """The coverage of a run.

    Args:
        expected: the engines asked for, in order -> the quantities each computes (an engine
            that computes some quantities only is not a gap on the others).
        quantities: the quantities the run compares.
        computed: quantity -> the engines that computed it (and so were compared on it).
        reasons: ``(engine, quantity)`` -> why the engine has no value of it;
            ``(engine, None)`` -> why the engine was not built at all (the file refused).
        allowed: the ``--allow-missing`` arguments.
    """
    quantities = tuple(quantities)
    expected = {e: tuple(qs) for e, qs in expected.items()}
    compared = {q: tuple(e for e in expected if e in set(computed.get(q, ()))) for q in
                quantities}
    gaps = []
    for e, qs in expected.items():
        missing = tuple(q for q in quantities if q in qs and e not in compared[q])
        if not missing:
            continue
        why = reasons.get((e, None)) or "; ".join(dict.fromkeys(
            reasons[(e, q)] for q in missing if (e, q) in reasons)) or "no values"
        gaps.append(Gap(e, missing, why))
    return Coverage(tuple(expected), compared, tuple(gaps)).allow(allowed)
