"""Distance-leg robot files rewritten with general chain legs (the same machine): the chain
path's agreement tests build both and compare."""

from __future__ import annotations

from pathlib import Path

import yaml

#: distance chains -> general joints (U as two revolutes about x then y; the S at the platform
#: is the point closure)
PLANAR_RPR = [{"type": "R"}, {"type": "P", "axis": [1, 0], "actuated": True}]
SPATIAL_UPS = [{"type": "R", "axis": [1, 0, 0]}, {"type": "R", "axis": [0, 1, 0]},
               {"type": "P", "axis": [0, 0, 1], "actuated": True}]


def as_chains(src: Path, out: Path, name: str) -> Path:
    """Rewrite every R-P-R / U-P-S / R-P-S leg of ``src`` as a chain leg; writes ``out``."""
    doc = yaml.safe_load(src.read_text())
    doc["name"] = name
    legs = []
    for leg in doc["legs"]:
        joints = tuple(leg.pop("joints"))
        leg.pop("actuated")
        if joints == ("R", "P", "S"):  # the base revolute about the leg's axis, P along z
            chain = [{"type": "R", "axis": leg.pop("axis")},
                     {"type": "P", "axis": [0, 0, 1], "actuated": True}]
        else:
            chain = {("R", "P", "R"): PLANAR_RPR, ("U", "P", "S"): SPATIAL_UPS}[joints]
        legs.append({**leg, "chain": [dict(j) for j in chain]})
    doc["legs"] = legs
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def urdf_as_chains(sidecar: Path, out: Path, name: str) -> Path:
    """The URDF sidecar ``sidecar`` with ``chains: true`` (every leg a chain leg) and ``name``."""
    doc = yaml.safe_load(sidecar.read_text())
    doc["name"] = name
    doc["chains"] = True
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out
