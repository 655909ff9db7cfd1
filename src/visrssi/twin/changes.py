"""Changes to the site between sessions, as happen in a real building (`twin.changes`, docs/twin.md).

    changes:
      - {session: s03, kind: move_gateway, gateway: gw2, by_m: [3.0, 0.0]}
      - {session: s02, kind: gateway_off, gateway: gw4}
      - {session: s04, kind: add_box, box: {name: door, min: [3.4, 6.45], max: [4.95, 6.55],
                                            z: [0, 2.1], material: plaster}}

Each change edits the world description a session is simulated in; site.json keeps the surveyed
site, as a real one would until someone re-surveys. The radio reacts by its own physics: a moved
gateway's path loss and COST-231 wall losses are computed from its new position, a gateway that is
off uploads nothing (as in a drop-out that lasts the session), and a box added is an obstacle for
the robot and, by its material's wall class, a COST-231 loss for every ray through it (a closed
door: a light wall, 3.4 dB; a concrete obstacle: a heavy one, 6.9 dB).
"""

from __future__ import annotations

import copy
from typing import Any, Iterable, Mapping

import numpy as np

KINDS = ("move_gateway", "gateway_off", "add_box")


class ChangeError(ValueError):
    """A `twin.changes` entry does not fit the world; the message names the entry."""


def for_session(changes: Iterable[Mapping[str, Any]], session: str) -> list[dict]:
    return [dict(c) for c in changes if c["session"] == session]


def _gateway(spec: dict, change: Mapping[str, Any], where: str) -> dict:
    for gateway in spec["gateways"]:
        if gateway["name"] == change.get("gateway"):
            return gateway
    names = ", ".join(g["name"] for g in spec["gateways"])
    raise ChangeError(f"{where}: no gateway {change.get('gateway')!r} in the world (it has {names})")


def check(changes: Iterable[Mapping[str, Any]], sessions: Iterable[str], spec: Mapping[str, Any]) -> None:
    """Raise ChangeError unless every change names a session of the build and fits the world, so
    that a mistyped session or gateway stops the run before any job instead of being dropped."""
    changes, sessions = list(changes), list(sessions)
    for i, change in enumerate(changes):
        if change["session"] not in sessions:
            raise ChangeError(f"twin.changes entry {i} ({change.get('kind')}) names session {change['session']!r}, "
                              f"which this build does not have (its sessions: {', '.join(sessions)}); "
                              "fix the session or raise twin.sessions")
    for session in sessions:
        apply(spec, for_session(changes, session),
              indices=[i for i, c in enumerate(changes) if c["session"] == session])


def apply(spec: Mapping[str, Any], changes: Iterable[Mapping[str, Any]],
          indices: Iterable[int] | None = None) -> tuple[dict, list[dict]]:
    """The world description with `changes` applied, and their truth record (positions before and
    after, in world metres). `indices` number the changes in errors as in twin.changes."""
    spec = copy.deepcopy(dict(spec))
    truth = []
    changes = list(changes)
    for i, change in zip(indices if indices is not None else range(len(changes)), changes):
        where = f"twin.changes entry {i} ({change.get('kind')} in {change.get('session')})"
        kind = change.get("kind")
        record = {"session": change["session"], "kind": kind}
        if kind == "move_gateway":
            if "by_m" not in change:
                raise ChangeError(f"{where}: needs by_m, the move [dx, dy] or [dx, dy, dz] in metres")
            gateway = _gateway(spec, change, where)
            before = np.array(gateway["position"], float)
            by = np.zeros(3)
            by[:len(change["by_m"])] = change["by_m"]
            after = before + by
            width, depth, height = spec["size"]
            if not (0 <= after[0] <= width and 0 <= after[1] <= depth and 0 <= after[2] <= height):
                raise ChangeError(f"{where}: moves {gateway['name']} to {after.round(3).tolist()}, "
                                  f"outside the {width} x {depth} x {height} m room")
            gateway["position"] = after.tolist()
            record |= {"gateway": gateway["name"], "from": before.round(4).tolist(),
                       "to": after.round(4).tolist(), "moved_m": round(float(np.linalg.norm(by)), 4)}
        elif kind == "gateway_off":
            gateway = _gateway(spec, change, where)
            gateway["powered"] = False
            record |= {"gateway": gateway["name"]}
        elif kind == "add_box":
            box = change.get("box")
            if not isinstance(box, Mapping) or not {"name", "min", "max", "z", "material"} <= set(box):
                raise ChangeError(f"{where}: box needs name, min, max, z and material, as the world's boxes")
            if box["material"] not in spec["materials"]:
                raise ChangeError(f"{where}: box material {box['material']!r} is not one of the world's materials "
                                  f"({', '.join(spec['materials'])})")
            spec["boxes"].append(dict(box))
            record |= {"box": dict(box), "wall_class": spec["materials"][box["material"]]["wall"]}
        else:
            raise ChangeError(f"{where}: kind must be one of {', '.join(KINDS)}")
        truth.append(record)
    return spec, truth
