"""Agreement: the paper's cross-check of one aircraft's solution against the others' tags.

The paper leaves the rule open (docs/algorithm.md). Ours: after each evaluation the aircraft
compares its solution with the tags (preferred maneuvers) its cooperative participants last
sent. When some disagree, the one of {itself and the disagreeing participants} with the
smallest id keeps its own solution ('leader'); every other one takes the disagreeing
participants' tags as fixed and picks its best reply to them ('follow'). So in one or two
evaluation rounds every pair settles on the smallest id's choice, never flip-flopping, and every
aircraft decides the same way from the same data.

Before a maneuver is flown (trigger 'activation') every participant's tag is taken as fixed:
the aircraft replies best to what each has declared it will fly.
"""

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

from .belief import Belief

if TYPE_CHECKING:
    from .evaluation import MemberOptions


def tag_of(belief: Belief, member_id: str, now: float) -> str | None:
    """Return the tag `member_id` last sent, if its message is fresh; else None."""
    message = belief.fresh(member_id, now)
    return None if message is None else message.tag


def fix_to_tags(members: Sequence['MemberOptions'], belief: Belief, now: float) -> None:
    """Fix each given member (never the aircraft itself) to its fresh tag, where it has one."""
    for member in members:
        tag = tag_of(belief, member.id, now)
        if tag is not None and tag in member.maneuvers:
            member.fixed = member.maneuvers.index(tag)


def disagreeing(members: Sequence['MemberOptions'], solution: Mapping[str, str], belief: Belief,
                now: float) -> list['MemberOptions']:
    """Return the members whose fresh tag differs from what `solution` chose for them."""
    found = []
    for member in members[1:]:
        tag = tag_of(belief, member.id, now)
        if tag and tag != solution[member.id]:
            found.append(member)
    return found


def leads(own_id: str, disagreeing_members: Iterable['MemberOptions']) -> bool:
    """Return whether this aircraft keeps its own solution: the smallest id of the dispute."""
    return min([own_id] + [m.id for m in disagreeing_members]) == own_id
