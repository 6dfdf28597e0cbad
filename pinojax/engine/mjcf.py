"""Simulation settings written into an MJCF, so that an exported robot runs as it evolved.

MuJoCo's own options (timestep, integrator, solver and line-search iterations) go into
`<option>`; every field of `SimConfig`, these included, is also recorded under `<custom>` as
`pinojax/sim/<field>` (`<numeric>` for numbers, `<text>` for names), where plain MuJoCo keeps
it (`model.numeric("pinojax/sim/episode_s").data`) and `read_settings` reads it back.
"""

from __future__ import annotations

import dataclasses
import typing
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import mujoco

from pinojax.engine.sim_config import ADDED_LATER, MJCF_INTEGRATORS, SimConfig

PREFIX = "pinojax/sim/"

#: SimConfig fields -> MJCF <option> attributes.
_OPTIONS = {"timestep_s": "timestep", "solver_iterations": "iterations",
            "line_search_iterations": "ls_iterations"}


def with_settings(xml: str, sim: SimConfig) -> str:
    """`xml` (an MJCF document) with `sim`'s solver options and all its fields recorded."""
    root = ElementTree.fromstring(xml)
    option = root.find("option")
    if option is None:
        option = ElementTree.SubElement(root, "option")
    for field, attribute in _OPTIONS.items():
        option.set(attribute, f"{getattr(sim, field):.12g}")
    option.set("integrator", MJCF_INTEGRATORS[sim.integrator])
    custom = root.find("custom")
    if custom is None:
        custom = ElementTree.SubElement(root, "custom")
    for field in dataclasses.fields(sim):
        value = getattr(sim, field.name)
        if isinstance(value, str):
            ElementTree.SubElement(custom, "text", name=PREFIX + field.name, data=value)
        else:
            ElementTree.SubElement(custom, "numeric", name=PREFIX + field.name,
                                   data=repr(float(value)))
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="unicode") + "\n"


def read_settings(mj_model) -> SimConfig:
    """The SimConfig recorded in a model compiled from `with_settings`' MJCF. A setting added
    to SimConfig after the file was written (`sim_config.ADDED_LATER`) reads as its default; any
    other missing one is a KeyError."""
    values = {}
    for field, kind in typing.get_type_hints(SimConfig).items():
        name = PREFIX + field
        if field in ADDED_LATER and mujoco.mj_name2id(
                mj_model, mujoco.mjtObj.mjOBJ_NUMERIC, name) < 0:
            continue
        if kind is str:
            index = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_TEXT, name)
            start = mj_model.text_adr[index]
            values[field] = mj_model.text_data[start:start + mj_model.text_size[index] - 1].decode()
        else:
            values[field] = kind(mj_model.numeric(name).data[0])
    return SimConfig(**values)


def load_model(path) -> mujoco.MjModel:
    """The MjModel of the MJCF file `path`; a one-line ValueError naming the file if it is
    missing or does not compile (MuJoCo's own message runs over several lines)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path.parent} has no {path.name}")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as error:
        raise ValueError(f"{path} does not compile ({' '.join(str(error).split())})") from None
