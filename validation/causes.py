"""Why engines disagree: one ``cause:`` line per reason, in the words of ``zrp diff``.

Four sources, in this order:

1. **The descriptions.** Models of one arm that differ (a URDF and its MJCF): the
   differences :func:`zrp.diff.diff_arms` finds between the first model and each other one.
2. **What a loader did.** An engine's notes that say it changed the model (MuJoCo's compiler
   balanced an inertia that violates the triangle inequality).
3. **Each engine's own model, read back** (:mod:`zrp.validation.readback`): ``zrp diff`` of the
   model as the engine's library holds it after parsing against the description, with exact
   values; a difference with the signature of a known parser defect
   (:mod:`zrp.validation.defects`) is named as that defect, with the element of the file, the
   library's version and the upstream reference.
4. **What an engine's torques say**, only for an engine whose model cannot be read back: it is
   treated as a black box, its inverse dynamics on the run's states compared with its own
   model's description through the joint-torque regressor (:func:`zrp.regressor.regressor`).
   The gravity-free part ``tau(q, qd, qdd) - tau(q, 0, 0)`` is linear in the inertial
   parameters; least squares, one physical quantity of one link at a time (a link's mass, its
   mass centre, its inertia, a joint's armature or damping), finds the few that explain the
   engine's difference from the description, and the static part ``tau(q, 0, 0)`` then gives
   the gravity the engine acts with. An engine that computes the description's torques has
   no cause here.

A line is printed only where it can move a disagreeing comparison (:func:`moves`: damping or
a mass cannot explain a hand pose; a placement or an axis can move everything).
A disagreement between two engines that none of these explains gets ``cause: not found``.
"""

from __future__ import annotations

import numpy as np

from zrp.arm import PASSIVE, Arm
from zrp.diff import diff_arms, passive_terms, vector_text
from zrp.errors import one_line
from zrp.regressor import inertial_parameters, regressor

from .quantities import TABLE

#: states of the run used for the identification (the first ones)
FIT_STATES = 128
#: an engine whose gravity-free torques differ from the description's by less than this
#: relative to their largest is taken to compute the description (round-off of the engines
#: is ~1e-13; the run's tolerance is usually 1e-9)
FIT_FLOOR = 1e-10
#: at most this many quantities are named per engine
MAX_CAUSES = 4
#: a quantity is named when it explains at least this fraction of what remains
EXPLAINS = 0.5
#: identification is done when what remains is below this fraction of the difference
DONE = 1e-3


def find_causes(models, engines_of: dict, states, comparisons, *,
                tolerance: float = 1e-9) -> list[str]:
    """The ``cause:`` lines of a run (empty when every comparison agrees).

    A line is kept only where it can move a disagreeing comparison: its scope (the two
    descriptions, or one engine) covers the comparison and its quantity is one the
    difference moves (:func:`moves`: an inertia moves no hand pose, damping no Jacobian, a
    tool frame no torque). Every disagreeing comparison no kept line covers is counted in
    one ``cause: not found`` line.

    Args:
        models: the run's models (:class:`zrp.validation.run._Model`: name, arm, path, kind, notes).
        engines_of: model name -> the engines to explain (read back, else black boxes
            computing torques).
        states: the run's :class:`zrp.validation.states.StateSet` (SI).
        comparisons: the run's :class:`zrp.validation.compare.QuantityComparison` list.
        tolerance: relative change of a description's quantity that counts (as ``zrp diff``).
    """
    failed = [c for c in comparisons if not c.passed]
    if not failed:
        return []
    found: list[tuple[str, tuple, frozenset]] = []  # (line, scope, quantities it moves)
    for i, a in enumerate(models):
        for b in models[i + 1:]:
            diff = diff_arms(a.arm, b.arm, tolerance=tolerance, passive_a=_passive(a),
                             passive_b=_passive(b))
            found += [(f"cause: {a.name} vs {b.name}: {line}{_hint(line, a, b)}",
                       ("models", a.name, b.name), what)
                      for line, what in _diff_lines(diff)]

    involved = {c.engine_a for c in failed} | {c.engine_b for c in failed}
    for m in models:
        for note in m.notes:
            # an engine that computes with a model other than the file's, and says so (every
            # adapter's note says "NOT the file's" there; a note that MuJoCo balanced an inertia
            # and zrp set the exact one back is no cause)
            if "NOT the file's" in note:
                found.append((f"cause: {note}", ("engine", note.split(":", 1)[0]), EVERYTHING))
        for e in engines_of.get(m.name, []):
            if e.name not in involved:
                continue
            lines = model_causes(e, m, tolerance)
            if lines is None:  # no model to read back: what its torques fit
                try:
                    lines = [(x, TORQUES if ": gravity:" not in x else GRAVITY_MOVES)
                             for x in engine_causes(e, m.arm.to_si(), states)]
                except Exception as exc:  # what it raised is the run's coverage note already
                    lines = [(f"cause: {e.name}: its torques could not be identified: "
                              f"{one_line(exc)}", TORQUES)]
            found += [(line, ("engine", e.name), what) for line, what in lines]

    # model -> the quantities whose errors its mass matrix's conditioning explains
    ill: dict[str, set[str]] = {}
    conditioning = []
    for m in models:
        solving = [c for c in failed
                   if c.quantity in SOLVES_WITH_M and m.name in c.model.split(" vs ")]
        if solving:
            worst_q = [c.worst_state["q"] for c in solving if "q" in c.worst_state]
            line, explained = conditioning_cause(m.name, m.arm.to_si(), states,
                                                 {c.quantity: c.tolerance for c in solving},
                                                 worst_q)
            if line:
                conditioning.append(line)
                ill[m.name] = explained

    kept = [(line, scope, what) for line, scope, what in found
            if any(c.quantity in what and _covers(scope, c) for c in failed)]
    out = [line for line, _, _ in kept] + conditioning
    unexplained = []
    for c in failed:
        ma, _, mb = c.model.partition(" vs ")
        if any(c.quantity in what and _covers(scope, c) for _, scope, what in kept):
            continue
        if any(c.quantity in ill.get(x, ()) for x in (ma, mb or ma)):
            continue
        unexplained.append(c)
    if unexplained:
        worst = max(unexplained, key=lambda c: c.max_rel)
        pairs = sorted({c.pair for c in unexplained})
        out.append(f"cause: not found: {len(unexplained)} disagreements ({', '.join(pairs[:3])}"
                   f"{', ...' if len(pairs) > 3 else ''}; worst {worst.quantity} "
                   f"{worst.max_rel:.2e}) are explained neither by the descriptions, nor by "
                   "the engines' models read back, nor by the parameters identified from "
                   "their torques")
    return out


#: the quantities of a run (:data:`zrp.validation.quantities.TABLE`)
EVERYTHING = frozenset(TABLE)
#: those of the hand alone: kinematics
KINEMATICS = frozenset({"hand_pose", "hand_jacobian"})
#: those the masses, mass centres, inertias and passive terms can move
TORQUES = EVERYTHING - KINEMATICS
#: gravity moves every torque but none of the mass matrix
GRAVITY_MOVES = TORQUES - {"mass_matrix"}
#: each ``zrp diff`` quantity -> the run's quantities a difference in it can move (the
#: difference's own measured effects on tau and on the hand pose then narrow it, :func:`moves`)
MOVES = {"placement": EVERYTHING, "joint type": EVERYTHING, "axis": EVERYTHING,
         "joint centre": EVERYTHING, "mass": TORQUES, "mass centre": TORQUES,
         "inertia": TORQUES, "tool frame": KINEMATICS, "gravity": GRAVITY_MOVES,
         "limits": frozenset(), "damping": GRAVITY_MOVES, "friction": GRAVITY_MOVES,
         "armature": TORQUES}


def moves(d, floor: float = 0.0) -> frozenset:
    """The run's quantities a :class:`zrp.diff.Difference` can move: those of its kind
    (:data:`MOVES`) that its measured effect reaches (none of the torques' where alone it moves
    tau by ``floor`` or less, none of the hand's where it moves the hand pose by so little)."""
    out = frozenset()
    if d.effect > floor:
        out |= MOVES[d.quantity] & TORQUES
    if d.pose_effect > floor:
        out |= MOVES[d.quantity] & KINEMATICS
    return out


def _diff_lines(diff, floor: float = 0.0) -> list[tuple[str, frozenset]]:
    """A diff's lines, each with the quantities it moves (the rounding line: its members');
    a line that moves nothing above ``floor`` is left out."""
    out = [(d.line(), moves(d, floor)) for d in diff.differences if d not in diff.rounded]
    out = [(line, what) for line, what in out if what]
    if diff.rounding:
        out.append((diff.rounding, frozenset().union(*(moves(d) for d in diff.rounded))))
    return out


def _covers(scope: tuple, c) -> bool:
    """Whether a cause of ``scope`` (``("models", A, B)`` or ``("engine", name)``) concerns
    comparison ``c``."""
    if scope[0] == "engine":
        return scope[1] in (c.engine_a, c.engine_b)
    ma, _, mb = c.model.partition(" vs ")
    return {ma, mb or ma} == {scope[1], scope[2]}


def model_causes(engine, model, tolerance: float) -> list[tuple[str, frozenset]] | None:
    """``cause:`` lines from ``engine``'s model read back (:mod:`zrp.validation.readback`)
    against the description: ``zrp diff``'s lines with exact values, or, where a difference
    has the signature of a known parser defect (:mod:`zrp.validation.defects`), the defect's
    message naming the element of the file, the library's version and the upstream reference.
    Each with the quantities it moves. None when the engine's model cannot be read back (no
    ``read_back``, or it fails); ``[]`` when it is the description's."""
    from .coverage import engine_kind
    from .defects import Context, recognise
    from .readback import read_back

    chain = model.chain
    base, tip = (chain.base, chain.tip) if chain is not None else (model.arm.base_link,
                                                                   model.arm.tip_link)
    try:
        held = read_back(engine, base, tip)
    except Exception:  # its model is not one zrp can read as this chain: its torques, then
        return None
    if held is None:
        return None
    # every engine runs rigid-body dynamics alone (damping, friction, armature off, as MuJoCo's
    # rigid_body_only sets them), so what it holds of the passive terms explains nothing
    rigid = held.arm.replace(**{f: getattr(model.arm, f) for f in PASSIVE})
    diff = diff_arms(model.arm, rigid, tolerance=tolerance)
    out = []
    # what moves tau or the hand by less than a tenth of the tolerance explains no
    # disagreement: a library's round-off in what it holds (Bullet's principal axes, 1e-8)
    for line, what in _diff_lines(diff, 0.1 * tolerance):
        d = next((x for x in diff.differences if x.line() == line), None)
        message = None
        if d is not None and model.path is not None and chain is not None:
            message = recognise(Context(engine, model.path, model.kind, chain.links, held, d,
                                        tuple(diff.differences)), engine_kind(engine.name))
            if message == "":  # said under another line of the same defect
                continue
            if message:
                line = (f"{message}; alone it moves tau by {d.effect:.2g} of the largest "
                        f"torque and the hand pose by {d.pose_effect:.2g}")
        out.append((f"cause: {engine.name}: {line}", what))
    return out


#: the quantities whose values solve with the mass matrix (H^-1), so that its conditioning
#: scales the engines' round-off in them
SOLVES_WITH_M = ("forward_dynamics", "forward_dynamics_derivatives")
#: relative differences the engines' round-off gives without any ill-conditioning (1000 eps)
ROUND_OFF = 1e3 * np.finfo(float).eps


def conditioning_cause(name: str, arm: Arm, states, tolerances: dict[str, float],
                       worst_q: list | None = None) -> tuple[str | None, set[str]]:
    """A ``cause:`` line when ``arm``'s mass matrix at the run's states is so ill-conditioned
    (or singular) that what solves with it turns the engines' round-off into relative
    differences above the tolerance, and the quantities it explains.

    Forward dynamics solves with H once, so its round-off grows to about cond(H) eps; its
    derivatives solve with H twice (qdd, then -H^-1 d tau / dx with qdd inside d tau / dx), so
    to about cond(H)^2 eps. The condition number is taken at the first :data:`FIT_STATES`
    states and at ``worst_q``, the worst states of the failing comparisons (SI). Below a
    tolerance of :data:`ROUND_OFF` the engines differ by round-off however well-conditioned
    H is, so there the conditioning explains nothing.

    Args:
        tolerances: the failing quantities (of :data:`SOLVES_WITH_M`) -> their tolerance.

    Returns:
        ``(line or None, the quantities of tolerances the line explains)``.
    """
    from zrp.direct_dynamics import mass_matrix

    count = min(FIT_STATES, states.count)
    q = np.asarray(states.q[:count], dtype=float)
    if worst_q:
        q = np.concatenate([q, np.asarray(worst_q, dtype=float).reshape(-1, arm.n)])
    eig = np.linalg.eigvalsh(mass_matrix(arm, q))  # ascending, per state
    top = eig[:, -1]
    low = eig[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(low > 0, top / low, np.inf)
    worst = float(cond.max())
    eps = np.finfo(float).eps
    reach = {"forward_dynamics": worst * eps, "forward_dynamics_derivatives": worst**2 * eps}
    explained = {k for k, tol in tolerances.items()
                 if tol >= ROUND_OFF and reach.get(k, 0.0) > tol}
    if not explained:
        return None, set()
    light = [f"{j + 1} {arm.joint_names[j]!r}" for j in range(arm.n)
             if arm.mass[j] <= 1e-6 * max(float(arm.mass.sum()), 1e-300)
             or np.linalg.eigvalsh(arm.inertia[j])[-1] <= 1e-12 * arm.moment_scale()]
    what = (f"singular (smallest eigenvalue {float(low.min()):.3g})" if not np.isfinite(worst)
            else f"ill-conditioned (condition number up to {worst:.3g})")
    return (f"cause: {name}: the mass matrix is {what} at the run's states, so forward "
            f"dynamics and its derivatives, which solve with it, turn round-off ({eps:.1e}) "
            f"into relative differences up to {min(reach['forward_dynamics'], 1.0):.2g} "
            f"(cond eps) and {min(reach['forward_dynamics_derivatives'], 1.0):.2g} "
            "(cond^2 eps, the derivatives solving with it twice)"
            + (f"; links without mass or inertia: joint {', '.join(light)}" if light else "")
            + ("; the engines' forward dynamics are not defined there" if not
               np.isfinite(worst) else "")), explained


def _passive(model) -> dict:
    if model.path is None:
        return {}
    try:
        return passive_terms(model.path)
    except (ValueError, OSError):  # the file was read once already; be safe
        return {}


def _hint(line: str, a, b) -> str:
    """What the loaders did that explains a description's line, if known."""
    if ": gravity:" not in line:
        return ""
    said = [f"{m.name} sets no gravity: MuJoCo's default 9.81" for m in (a, b)
            if m.kind == "mjcf" and m.path is not None and not _sets_gravity(m.path)]
    said += [f"{m.name} is a URDF, which has no gravity: standard 9.80665 along -z"
             for m in (a, b) if m.kind == "urdf"]
    return f" ({'; '.join(said)})" if said else ""


def _sets_gravity(path) -> bool:
    from lxml import etree

    root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True))
    return any(el.get("gravity") is not None for el in root.getroot().iter("option"))


# -- identification of an engine's effective parameters ------------------------------------------


def _directions(arm: Arm) -> list[tuple[int, str, np.ndarray]]:
    """Per link, the parameter directions of its physical quantities, ``(j, quantity, D)`` with
    D ``(10 n, k)``: d pi / d(mass) at a fixed mass centre and central inertia (k = 1), d pi /
    d(mass centre) (k = 3, linearised), d pi / d(central inertia) (k = 6)."""
    n = arm.n
    out = []
    for j in range(n):
        m, c = float(arm.mass[j]), np.asarray(arm.c[j], float)

        def par(M):  # a symmetric 3x3 in the parameter order xx, xy, yy, xz, yz, zz
            return np.array([M[0, 0], M[0, 1], M[1, 1], M[0, 2], M[1, 2], M[2, 2]])

        mass = np.zeros((10 * n, 1))
        mass[10 * j, 0] = 1.0
        mass[10 * j + 1:10 * j + 4, 0] = c
        mass[10 * j + 4:10 * j + 10, 0] = par(c @ c * np.eye(3) - np.outer(c, c))
        centre = np.zeros((10 * n, 3))
        for k in range(3):
            e = np.eye(3)[k]
            centre[10 * j + 1 + k, k] = m
            centre[10 * j + 4:10 * j + 10, k] = par(
                m * (2 * c[k] * np.eye(3) - np.outer(e, c) - np.outer(c, e)))
        inertia = np.zeros((10 * n, 6))
        for k in range(6):
            inertia[10 * j + 4 + k, k] = 1.0
        out += [(j, "mass", mass), (j, "mass centre", centre), (j, "inertia", inertia)]
    return out


def identify(engine, arm: Arm, states) -> dict:
    """The quantities whose change explains ``engine``'s torques, from its outputs alone.

    Returns:
        ``{"relative": gravity-free torque difference from the description (relative to the
        largest), "found": [(j, quantity, fitted value, explained fraction)], "remaining":
        fraction of the difference left unexplained, "gravity": the gravity the static torques
        fit (or None)}``.
    """
    count = min(FIT_STATES, states.count)
    q, qd, qdd = states.q[:count], states.qd[:count], states.qdd[:count]
    zero = np.zeros_like(q)
    tau = np.asarray(engine.inverse_dynamics(q, qd, qdd), float)
    static = np.asarray(engine.inverse_dynamics(q, zero, zero), float)
    Y0 = regressor(arm, q, qd, qdd, gravity=np.zeros(3)).reshape(-1, 10 * arm.n)
    pi = inertial_parameters(arm).ravel()
    D = (tau - static).ravel()
    r = D - Y0 @ pi
    scale = max(float(np.abs(D).max()), 1e-300)
    result = {"relative": float(np.abs(r).max() / scale), "found": [], "remaining": 0.0,
              "gravity": None}
    found_pi = pi.copy()
    if result["relative"] > FIT_FLOOR:
        candidates = [(j, name, Y0 @ Dm, Dm) for j, name, Dm in _directions(arm)]
        n = arm.n
        for term, motion in (("armature", qdd), ("damping", qd)):
            for j in range(n):
                col = np.zeros((count, n))
                col[:, j] = motion[:, j]
                candidates.append((j, term, col.reshape(-1, 1), None))
        r0 = float(np.linalg.norm(r))
        rest = r.copy()
        for _ in range(MAX_CAUSES):
            best = None
            for j, name, C, Dm in candidates:
                x, *_ = np.linalg.lstsq(C, rest, rcond=None)
                left = float(np.linalg.norm(rest - C @ x))
                if best is None or left < best[0]:
                    best = (left, j, name, C, Dm, x)
            left, j, name, C, Dm, x = best
            before = float(np.linalg.norm(rest))
            if left > (1 - EXPLAINS) * before:
                break
            rest = rest - C @ x
            if Dm is not None:
                found_pi = found_pi + Dm @ x
            result["found"].append((j, name, _fitted(arm, j, name, x), 1 - left / before))
            if np.linalg.norm(rest) < DONE * r0:
                break
        result["remaining"] = float(np.linalg.norm(rest) / r0)
    # static torques: linear in gravity, with the parameters found
    G = np.stack([(regressor(arm, q, zero, zero, gravity=e) @ found_pi.reshape(-1)).ravel()
                  for e in np.eye(3)], axis=1)
    if np.abs(G).max() > 0:
        g, *_ = np.linalg.lstsq(G, static.ravel(), rcond=None)
        result["gravity"] = g
    return result


def _fitted(arm: Arm, j: int, name: str, x: np.ndarray):
    """The identified value of a quantity: the description's plus the fitted change."""
    if name == "mass":
        return float(arm.mass[j] + x[0])
    if name == "mass centre":
        return np.asarray(arm.mass_centres[j] + x)
    if name == "inertia":
        xx, xy, yy, xz, yz, zz = x
        return arm.inertia[j] + np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    return float(x[0])  # armature, damping: the description has none


def engine_causes(engine, arm: Arm, states) -> list[str]:
    """``cause:`` lines for an engine whose torques are not its description's (see
    :func:`identify`)."""
    res = identify(engine, arm, states)
    out = []
    for j, name, value, frac in res["found"]:
        where = f"joint {j + 1} {arm.joint_names[j]!r}"
        if name == "mass":
            was, now = f"{arm.mass[j]:.10g}", f"{value:.10g} kg"
        elif name == "mass centre":
            was, now = vector_text(arm.mass_centres[j]), vector_text(value) + " m"
        elif name == "inertia":
            iu = np.triu_indices(3)
            was = vector_text(arm.inertia[j][iu])
            now = vector_text(value[iu]) + " (xx, xy, xz, yy, yz, zz)"
        else:
            was, now = "0", f"{value:.6g}"
        out.append(f"cause: {engine.name}: {where}: {name}: its torques fit {now} where the "
                   f"description says {was} (least squares on {min(FIT_STATES, states.count)} "
                   f"of the run's states; explains {100 * frac:.4g}% of what remained)")
    g = res["gravity"]
    if g is not None:
        ga = np.asarray(arm.gravity, float)
        rel = np.linalg.norm(g - ga) / max(np.linalg.norm(ga), np.linalg.norm(g), 1e-300)
        if rel > 1e-9:
            out.append(f"cause: {engine.name}: arm: gravity: its static torques fit "
                       f"{vector_text(g)} m/s^2 where the description says {vector_text(ga)} "
                       f"({rel:.2g} relative)")
    if res["found"] and res["remaining"] > 0.1:
        out.append(f"cause: {engine.name}: {100 * res['remaining']:.2g}% of its torque "
                   "difference from the description is not explained by any one quantity")
    return out
