"""Mapping a source skeleton's joints onto kitsuke's canonical lower body.

Roles (the subject's own left and right): ``hip_l knee_l ankle_l heel_l
toe_l`` and the same with ``_r``. Hip, knee and ankle are required; heel and
toe are used where present. Joint names are matched case-insensitively after
dropping a namespace prefix (``mixamorig:LeftUpLeg`` -> ``leftupleg``), per
family (``FAMILIES``); a user's map names joints as written, or as matched so.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass

import numpy as np

from kitsuke.core.skeleton import Skeleton
from kitsuke.errors import KitsukeInputError

REQUIRED_ROLES = ("hip_l", "knee_l", "ankle_l", "hip_r", "knee_r", "ankle_r")
OPTIONAL_ROLES = ("heel_l", "toe_l", "heel_r", "toe_r")
ALL_ROLES = REQUIRED_ROLES + OPTIONAL_ROLES

# Each family: role part -> candidate name patterns. {Side}: Left/Right,
# {S}: L/R, {s}: l/r. The first candidate present wins.
FAMILIES: dict[str, dict[str, tuple[str, ...]]] = {
    "cgspeed/mixamo": {
        "hip": ("{Side}UpLeg",),
        "knee": ("{Side}Leg",),
        "ankle": ("{Side}Foot",),
        "heel": ("{Side}Heel",),
        "toe": ("{Side}ToeBase", "{Side}Toe"),
    },
    "daz": {
        "hip": ("{s}Thigh", "{s}ThighBend"),
        "knee": ("{s}Shin",),
        "ankle": ("{s}Foot",),
        "heel": ("{s}Heel",),
        "toe": ("{s}Toe",),
    },
    "character-creator": {
        "hip": ("CC_Base_{S}_Thigh",),
        "knee": ("CC_Base_{S}_Calf",),
        "ankle": ("CC_Base_{S}_Foot",),
        "heel": ("CC_Base_{S}_Heel",),
        "toe": ("CC_Base_{S}_ToeBase",),
    },
    "bandai": {
        "hip": ("UpperLeg_{S}",),
        "knee": ("LowerLeg_{S}",),
        "ankle": ("Foot_{S}",),
        "heel": ("Heel_{S}",),
        "toe": ("Toes_{S}",),
    },
    # Blender's Rigify and MakeHuman (thigh.L), Unreal's mannequin (thigh_l), Unity's humanoid
    # and Xsens (LeftUpperLeg), Daz Genesis 9 (l_thigh), the CMU ASF's own (lfemur)
    "blender": {
        "hip": ("thigh.{S}",),
        "knee": ("shin.{S}",),
        "ankle": ("foot.{S}",),
        "heel": ("heel.{S}", "heel.02.{S}"),
        "toe": ("toe.{S}",),
    },
    "unreal": {
        "hip": ("thigh_{s}",),
        "knee": ("calf_{s}",),
        "ankle": ("foot_{s}",),
        "toe": ("ball_{s}",),
    },
    "unity/xsens": {
        "hip": ("{Side}UpperLeg",),
        "knee": ("{Side}LowerLeg",),
        "ankle": ("{Side}Foot",),
        "toe": ("{Side}Toes", "{Side}Toe"),
    },
    "daz-genesis9": {
        "hip": ("{s}_thigh",),
        "knee": ("{s}_shin",),
        "ankle": ("{s}_foot",),
        "toe": ("{s}_toes",),
    },
    "cmu-asf": {
        "hip": ("{s}femur",),
        "knee": ("{s}tibia",),
        "ankle": ("{s}foot",),
        "toe": ("{s}toes",),
    },
    "3dsmax-biped": {  # its Bip01 prefix dropped (name_key)
        "hip": ("{S} Thigh", "{S}_Thigh"),
        "knee": ("{S} Calf", "{S}_Calf"),
        "ankle": ("{S} Foot", "{S}_Foot"),
        "toe": ("{S} Toe0", "{S}_Toe0"),
    },
    "generic": {
        "hip": ("{S}_Hip", "{Side}Hip", "{Side}_Hip", "{s}_hip"),
        "knee": ("{S}_Knee", "{Side}Knee", "{Side}_Knee", "{s}_knee"),
        "ankle": ("{S}_Ankle", "{Side}Ankle", "{Side}_Ankle", "{s}_ankle"),
        "heel": ("{S}_Heel", "{Side}Heel", "{s}_heel"),
        "toe": ("{S}_Foot", "{S}_Toe", "{Side}Toe", "{s}_toe"),
    },
}

# How each naming family spells a side: the patterns' {Side}, {S} and {s} per side.
SIDE_SPELLINGS = {"l": {"Side": "Left", "S": "L", "s": "l"}, "r": {"Side": "Right", "S": "R", "s": "r"}}


# Mixamo's namespace as some exporters write it; a Rigify rig's deforming bones (DEF-thigh.L);
# MotionBuilder's HumanIK character (Character1_LeftUpLeg); 3ds Max's Biped (Bip01 L Thigh, Bip001_L_Thigh)
_PREFIX = re.compile(r"^(mixamorig\d*_|DEF-|Character\d*_|Bip0*1[ _])", re.IGNORECASE)


def name_key(name: str) -> str:
    """A joint name as the patterns match it: namespace (``mixamorig:``, ``mixamorig1_``),
    Rigify's ``DEF-``, HumanIK's ``Character1_`` and Biped's ``Bip01`` dropped, lower case."""
    return _PREFIX.sub("", name.rsplit(":", 1)[-1]).lower()


@dataclass(frozen=True)
class LowerBodyMapping:
    """Which source joint plays each canonical role.

    Attributes
    ----------
    family
        Naming family found (``"user"`` for a user-given map).
    joints
        Role -> joint index in the source skeleton, for every role present.
    """

    family: str
    joints: dict[str, int]

    def names(self, skeleton: Skeleton) -> dict[str, str]:
        """Role -> the mapped joint's name in ``skeleton``."""
        return {role: skeleton.names[j] for role, j in self.joints.items()}


def _match_family(skeleton: Skeleton, patterns: dict[str, tuple[str, ...]]) -> dict[str, int]:
    index = {name_key(n): i for i, n in enumerate(skeleton.names)}
    found: dict[str, int] = {}
    for side, subs in SIDE_SPELLINGS.items():
        for part, candidates in patterns.items():
            for pattern in candidates:
                j = index.get(pattern.format(**subs).lower())
                if j is not None:
                    found[f"{part}_{side}"] = j
                    break
    return found


def check_mapping(skeleton: Skeleton, joints: dict[str, int], where: str) -> None:
    """Raise KitsukeInputError unless the legs form hip -> knee -> ankle chains of real length,
    each joint's name used once."""
    missing = [r for r in REQUIRED_ROLES if r not in joints]
    if missing:
        raise KitsukeInputError(where, f"no leg joints found for {', '.join(missing)} (no known rig's names; "
                                       f"give them with --map {missing[0]}=JointName,...)")
    for role, j in joints.items():
        if skeleton.names.count(skeleton.names[j]) > 1:  # which of the two is the leg's, by name?
            raise KitsukeInputError(f"{where}: joint {skeleton.names[j]}",
                                    f"named twice in the hierarchy, and it is the {role}: rename one")
    for side in "lr":
        chain = [f"hip_{side}", f"knee_{side}", f"ankle_{side}"] + [
            r for r in (f"toe_{side}",) if r in joints
        ]
        for upper, lower in itertools.pairwise(chain):
            a, b = joints[upper], joints[lower]
            if a == b or not skeleton.is_ancestor(a, b):
                raise KitsukeInputError(
                    where,
                    f"joint {skeleton.names[b]} ({lower}) is not below {skeleton.names[a]} ({upper})",
                )
            if skeleton.chain_length_m(a, b) <= 1e-9:
                raise KitsukeInputError(
                    where,
                    f"joint {skeleton.names[b]}: zero-length bone from {skeleton.names[a]}",
                )
        if f"heel_{side}" in joints and not skeleton.is_ancestor(
            joints[f"ankle_{side}"], joints[f"heel_{side}"]
        ):
            raise KitsukeInputError(where, f"heel joint {skeleton.names[joints[f'heel_{side}']]} is not below the ankle")


def find_mapping(
    skeleton: Skeleton, where: str, user_map: dict[str, str] | None = None
) -> LowerBodyMapping:
    """Find the lower-body mapping automatically, or apply a user-given one.

    Parameters
    ----------
    skeleton
        The source skeleton.
    where
        File name for error messages.
    user_map
        Role -> joint name. Roles given here override (or complete) the
        automatic match; with every required role given, no family is needed.

    Raises
    ------
    KitsukeInputError
        When no family matches all required roles, or a chain is broken.
    """
    best_family, best = "none", {}
    for family, patterns in FAMILIES.items():
        found = _match_family(skeleton, patterns)
        if sum(r in found for r in REQUIRED_ROLES) > sum(r in best for r in REQUIRED_ROLES):
            best_family, best = family, found
        if all(r in found for r in REQUIRED_ROLES):
            break
    joints = dict(best)
    if user_map:
        for role, name in user_map.items():
            if role not in ALL_ROLES:
                raise KitsukeInputError(where, f"unknown role {role!r} in joint map (roles: {', '.join(ALL_ROLES)})")
            joints[role] = _joint_named(skeleton, name, role, where)
        best_family = "user" if all(r in user_map for r in REQUIRED_ROLES) else f"{best_family}+user"
    check_mapping(skeleton, joints, where)
    return LowerBodyMapping(family=best_family, joints=joints)


def _joint_named(skeleton: Skeleton, name: str, role: str, where: str) -> int:
    """The joint a user's map names: by its name as written, else by the one name it matches as
    the automatic mapping matches (``LeftToeBase`` for ``mixamorig1:LeftToeBase``)."""
    try:
        return skeleton.index(name)
    except KeyError:
        pass
    same = [i for i, n in enumerate(skeleton.names) if name_key(n) == name_key(name)]
    if len(same) == 1:
        return same[0]
    why = f"matches {len(same)} joints" if same else "not in the skeleton"
    raise KitsukeInputError(where, f"joint map names {name!r} for {role}, {why}")


def parse_map_argument(text: str) -> dict[str, str]:
    """Parse ``role=Joint,role=Joint`` (the CLI's ``--map``)."""
    out: dict[str, str] = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        role, sep, name = item.partition("=")
        if not sep or not name:
            raise KitsukeInputError("--map", f"expected role=JointName, got {item!r}")
        if role.strip() in out:  # the last one won, without a word
            raise KitsukeInputError("--map", f"{role.strip()} given twice ({out[role.strip()]!r} and {name.strip()!r})")
        out[role.strip()] = name.strip()
    if not out:
        raise KitsukeInputError("--map", f"no role=JointName pairs in {text!r} (leave --map out for the automatic mapping)")
    return out


def leg_length_m(skeleton: Skeleton, joints: dict[str, int]) -> float:
    """Mean rest length hip -> ankle over both legs, in the skeleton's units."""
    return float(
        np.mean([skeleton.chain_length_m(joints[f"hip_{s}"], joints[f"ankle_{s}"]) for s in "lr"])
    )
