"""The resource scheduler, after Lamarche & Donikian (2002).

Exclusive resources are semaphores attached to states: a machine holds the
union of the ``uses`` of its active states.  Every tick each machine taking part
in a resource decision (a *participant*) offers **options**:

* ``go``: fire some of its fireable transitions (at most one per region);
  weight ``priority x preference`` (summed over the transitions fired), holding
  afterwards the resources of its new configuration;
* ``stay``: weight 0, keep what it holds;
* ``preempt``: a forced transition to its adaptation state that releases the
  contested resources; weight ``-(priority + margin)``, plus the weight of the
  holder's best ``go`` keeping those resources when it has one (a holder moving
  between two states that use them is as preemptible as one staying: the
  arbitration adds it, ``hpts.arbitration``).  Only offered when the
  machine is interruptible, has an adaptation state for them and has held them
  for at least the hysteresis ``min_hold``.

So a stronger request ``Q`` takes a resource from a holder ``H`` exactly when
``priority(Q) x preference > priority(H) + margin`` (the margin is the
hysteresis that keeps close competitors from flickering).

The scheduler picks one option per participant maximising the total weight
under two constraints: (1) no resource is held by two participants after the
tick; (2) **admission** (deadlock avoidance): a ``go`` option's whole
*inherited* set -- the resources of the target and of every resource-using
successor -- must be obtainable: each such resource is either free or held by a
weaker participant that could be made to yield it.

Search: participants are split into connected components (linked by the
resources their options hold or inherit).  Each component is searched exactly
(depth-first, branch and bound, resource clashes pruned at once) within a
budget of :data:`NODE_BUDGET` search nodes -- always enough for a handful of
machines, and for dozens contending for one resource; a component that
exhausts the budget (the search is exponential in general), or that has more
than :data:`EXACT_MAX` participants (say 1 500 machines waiting for one
resource), is solved greedily, strongest option first, and the explanation
says so.  The search is a loop with an explicit stack, never a recursion, so
no component size can raise ``RecursionError`` out of ``Runtime.step()``.  Ties are broken
deterministically: participants in launch order, each one's options in the
order given (transitions by weight, then source order; then stay; then
preempt) -- the first best combination found wins.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

NODE_BUDGET = 5_000  # search nodes per component before falling back to greedy
EXACT_MAX = 100  # participants in a component above which it is solved greedily at once


@dataclass(slots=True)
class Option:
    kind: str  # "go" | "stay" | "preempt"
    weight: float
    holds: frozenset
    admit: frozenset = frozenset()  # inherited resources that must be obtainable
    moves: list = field(default_factory=list)  # runtime payload
    label: str = ""


@dataclass(slots=True)
class Participant:
    key: Any  # runtime payload (the machine instance; opaque to the scheduler)
    name: str
    order: int  # launch order (tie-break)
    priority: float
    options: list[Option]
    yieldable: frozenset = frozenset()  # resources its preempt option releases


def components(parts: list[Participant]) -> list[list[int]]:
    """Indices of participants grouped by shared resources (union-find)."""
    parent = list(range(len(parts)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    owner: dict[str, int] = {}
    for i, p in enumerate(parts):
        for o in p.options:
            for rs in (o.holds, o.admit):
                for r in rs:
                    j = owner.setdefault(r, i)
                    if j != i:
                        a, b = find(i), find(j)
                        if a != b:
                            parent[max(a, b)] = min(a, b)
    groups: dict[int, list[int]] = {}
    for i in range(len(parts)):  # i ascending: each group sorted, keyed by its least
        groups.setdefault(find(i), []).append(i)
    return sorted(groups.values(), key=lambda g: g[0])


def _admissible(parts: list[Participant], idx: list[int], choice: dict[int, int],
                margin: float) -> bool:
    holder: dict[str, int] = {}
    for i in idx:
        for r in parts[i].options[choice[i]].holds:
            holder[r] = i
    for i in idx:
        o = parts[i].options[choice[i]]
        if o.kind != "go":
            continue
        for r in o.admit:
            j = holder.get(r)
            if j is None or j == i:
                continue
            pj = parts[j]
            if r not in pj.yieldable or not pj.priority + margin < parts[i].priority:
                return False
    return True


def solve_component(parts: list[Participant], idx: list[int], margin: float) -> tuple[
        dict[int, int], bool]:
    """Best option per participant of one component; ``(choice, exact)``.

    Components of more than :data:`EXACT_MAX` participants go straight to the
    greedy solver: with a budget of :data:`NODE_BUDGET` nodes an exact search
    that deep could not even backtrack much, so it would be spent for nothing."""
    if len(idx) > EXACT_MAX:
        return _greedy(parts, idx, margin), False
    choice = one_resource(parts, idx)
    if choice is None:
        choice = one_holder(parts, idx, margin)
    if choice is not None:
        return choice, True
    choice = exact_search(parts, idx, margin, NODE_BUDGET)
    if choice is None:
        return _greedy(parts, idx, margin), False
    return choice, True


def one_resource(parts: list[Participant], idx: list[int]) -> dict[int, int] | None:
    """The answer of :func:`exact_search` for the plain crowd on one free resource, without
    the search; None when the component is not one.

    The crowd: a few participants (at most 8, at most 3 options each, and few
    enough combinations that the exact search would stay within its budget) whose
    options are ``go`` holding exactly one same resource ``r`` (inheriting nothing
    else) with a positive weight, then last a ``stay`` holding nothing (the order
    the runtime gives).  The best combination gives ``r`` to one of them, the
    others stay; the exact search, trying participants in order and each one's
    options in order and keeping the first of equal totals, finds first the first
    participant whose best option has the largest weight, and that option (its
    first one of that weight)."""
    if len(idx) > 8:
        return None
    combos = 1  # the exact search tries at most len(idx) x combos options: its budget
    r = None
    best_w, best_i, best_o = 0.0, -1, -1
    stays: dict[int, int] = {}
    for i in idx:
        options = parts[i].options
        if len(options) > 3:
            return None
        combos *= len(options)
        stay = -1
        for oi, o in enumerate(options):
            kind = o.kind
            if kind == "stay":
                if o.holds or oi != len(options) - 1:
                    return None
                stay = oi
                continue
            if kind != "go" or len(o.holds) != 1 or not o.weight > 0.0:
                return None
            if r is None:
                (r,) = o.holds
            elif r not in o.holds:
                return None
            if o.admit and not o.admit <= o.holds:
                return None
            if o.weight > best_w:
                best_w, best_i, best_o = o.weight, i, oi
        if stay < 0:
            return None
        stays[i] = stay
    if best_i < 0 or 1 + len(idx) * combos > NODE_BUDGET:
        return None
    stays[best_i] = best_o
    return stays


def one_holder(parts: list[Participant], idx: list[int], margin: float
                ) -> dict[int, int] | None:
    """The answer of :func:`exact_search` for a crowd asking for one resource that a
    machine holds, without the search; None when the component is not one.

    The component: one holder ``H`` whose options are ``stay`` holding exactly
    ``r`` then ``preempt`` holding nothing (weight ``-(priority + margin)`` < 0),
    and at most 7 others, each with ``go`` options holding exactly ``r``
    (inheriting nothing else, positive weights) then last a ``stay`` holding
    nothing.  Either everybody stays (total 0), or H is preempted and one ``go``
    of weight ``w`` fires (total ``w - (priority + margin)``): the best total, and
    on a tie the first combination in the search order of :func:`exact_search`
    (participants in ``idx`` order, options in order) -- the first participant
    offering the largest ``w``, its first option of that weight."""
    if len(idx) > 8:
        return None
    holder = -1
    r = None
    for i in idx:
        options = parts[i].options
        if len(options) == 2 and options[0].kind == "stay" and options[1].kind == "preempt":
            if holder >= 0 or len(options[0].holds) != 1 or options[1].holds:
                return None
            holder = i
            (r,) = options[0].holds
    if holder < 0 or not parts[holder].options[1].weight < 0.0:
        return None
    best_w, best_i, best_o = -float("inf"), -1, -1
    stays: dict[int, int] = {holder: 0}
    combos = 2
    for i in idx:
        if i == holder:
            continue
        options = parts[i].options
        if len(options) > 3 or options[-1].kind != "stay" or options[-1].holds:
            return None
        combos *= len(options)
        for oi in range(len(options) - 1):
            o = options[oi]
            if o.kind != "go" or o.holds != {r} or not o.weight > 0.0 or (
                    o.admit and not o.admit <= o.holds):
                return None
            if o.weight > best_w:
                best_w, best_i, best_o = o.weight, i, oi
        stays[i] = len(options) - 1
    if best_i < 0 or 1 + len(idx) * combos > NODE_BUDGET:
        return None
    # the total of H preempted + best_i's go, summed in search order (exactly as exact_search)
    total = 0.0
    for i in idx:
        if i == holder:
            total += parts[i].options[1].weight
        elif i == best_i:
            total += best_w
        else:
            total += 0.0
    if total < 0.0 or (total == 0.0 and holder < best_i):
        return stays  # everybody stays (on a tie: found first)
    stays[holder] = 1
    stays[best_i] = best_o
    return stays


def exact_search(parts: list[Participant], idx: list[int], margin: float,
           budget: int) -> dict[int, int] | None:
    """Exact branch and bound; None when more than ``budget`` nodes are needed.

    Depth-first over the participants in ``idx`` order, options in the order
    given; written as a loop with an explicit stack (one level per participant),
    so a component of any size never exhausts Python's recursion limit.  A node
    is counted each time an option is tried; a branch is cut when its total plus
    the best still possible cannot beat the best found (ties keep the first)."""
    n = len(idx)
    opts = [parts[i].options for i in idx]
    suffix = _bounds(opts)
    best: dict[int, int] | None = None
    best_w = -float("inf")
    chosen = [0] * n  # option index chosen at each level
    nxt = [0] * (n + 1)  # next option to try at each level
    totals = [0.0] * (n + 1)  # total weight of the levels above
    used: set[str] = set()
    nodes = 1  # the root
    k = 0
    while True:
        if k == n:  # a complete combination
            if totals[n] > best_w:
                choice = {idx[j]: chosen[j] for j in range(n)}
                if _admissible(parts, idx, choice, margin):
                    best, best_w = choice, totals[n]
        else:
            op = opts[k]
            oi = nxt[k]
            descended = False
            while oi < len(op):
                o = op[oi]
                oi += 1
                if o.holds and not used.isdisjoint(o.holds):
                    continue
                nodes += 1
                if nodes > budget:
                    return None
                t = totals[k] + o.weight
                if t + suffix[k + 1] <= best_w:
                    continue
                nxt[k], chosen[k], totals[k + 1] = oi, oi - 1, t
                used.update(o.holds)
                k += 1
                nxt[k] = 0
                descended = True
                break
            if descended:
                continue
        # level k is done: back to the previous level, releasing its choice
        if k == 0:
            break
        k -= 1
        used.difference_update(opts[k][chosen[k]].holds)
    return best  # None only if nothing is admissible: the caller goes greedy


def _bounds(opts: list[list[Option]]) -> list[float]:
    """``bound[k]``: an upper bound of the weight levels ``k..n-1`` can still add.

    The smaller of two bounds: the sum of each participant's best option, and --
    since the options chosen hold disjoint resources -- the sum over resources of
    the best option holding each, plus each participant's best option holding
    none (negative weights counted as 0).  The second one makes a crowd on one
    resource cheap to search: at most one of them can take it."""
    n = len(opts)
    bound = [0.0] * (n + 1)
    plain = 0.0  # sum of the best participant options
    free = 0.0  # sum of the best options holding nothing (>= 0)
    per_res: dict[str, float] = {}
    res_sum = 0.0
    for k in range(n - 1, -1, -1):
        op = opts[k]
        plain += max(o.weight for o in op)
        free += max([0.0] + [o.weight for o in op if not o.holds])
        for o in op:
            if o.weight > 0:
                for r in o.holds:
                    old = per_res.get(r, 0.0)
                    if o.weight > old:
                        per_res[r] = o.weight
                        res_sum += o.weight - old
        bound[k] = min(plain, res_sum + free)
    return bound


def _greedy(parts: list[Participant], idx: list[int], margin: float) -> dict[int, int]:
    order = sorted(idx, key=lambda i: (-max(o.weight for o in parts[i].options), parts[i].order))
    current: dict[str, int] = {}  # resources held now (their stay option)
    for i in idx:
        for o in parts[i].options:
            if o.kind == "stay":
                for r in o.holds:
                    current[r] = i
    used: dict[str, int] = {}
    forbid: dict[int, set] = {i: set() for i in idx}
    choice: dict[int, int] = {}
    for i in order:
        p = parts[i]
        for oi, o in enumerate(p.options):
            if any(r in used or r in forbid[i] for r in o.holds):
                continue
            ok = True
            takes: list[tuple[int, str]] = []
            for r in o.holds | (o.admit if o.kind == "go" else frozenset()):
                j = current.get(r)
                if j is None or j == i:
                    continue
                pj = parts[j]
                if j in choice:
                    if r in pj.options[choice[j]].holds:
                        ok = False
                        break
                    continue
                if r in o.holds:
                    if not (r in pj.yieldable and o.weight > pj.priority + margin):
                        ok = False
                        break
                    takes.append((j, r))
                elif not (r in pj.yieldable and pj.priority + margin < p.priority):
                    ok = False
                    break
            if not ok:
                continue
            for j, r in takes:
                forbid[j].add(r)
            for r in o.holds:
                used[r] = i
            choice[i] = oi
            break
        else:  # nothing fits: stay if possible, else preempt
            for oi, o in enumerate(p.options):
                if o.kind in ("stay", "preempt") and not any(r in used for r in o.holds):
                    choice[i] = oi
                    for r in o.holds:
                        used[r] = i
                    break
            else:
                choice[i] = len(p.options) - 1
    return choice
