"""Which plant a run uses: the fused Python ``World``, or an FMU inside the composed World.

``plant.kind`` (scenario) or ``hil run --plant`` decides; an FMU path is relative to the
scenario file that wrote it (like ``track.file``), or as given on the command line.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from device_models.composed import ComposedWorld
from device_models.world import World
from hil.errors import HilError
from hil.scenario import FmuSpec
from hil.scenario_loader import LoadedScenario

PATH_FIELD = ("plant", "fmu", "path")


def make_world(loaded: LoadedScenario, track, offset_mm: float, rng: np.random.Generator):
    """The World of one run: ``World`` for the Python plant, ``ComposedWorld`` around an ``FmuPlant``."""
    scenario = loaded.scenario
    if scenario.plant.kind == "python":
        return World(scenario, track, offset_mm, rng)
    from device_models.fmu_plant import FmuPlant  # fmpy loads in ~0.2 s: only for runs that use it

    path, shown = fmu_path(loaded)
    plant = FmuPlant(path, scenario.plant.fmu, scenario.plant, scenario.robot, 1.0 / scenario.run.control_rate_hz,
                     shown)
    return ComposedWorld(scenario, track, offset_mm, rng, plant=plant)


def fmu_path(loaded: LoadedScenario) -> tuple[Path, str]:
    """(the FMU file, how to name it in errors): relative paths from the folder of the file that wrote them."""
    written = Path(loaded.scenario.plant.fmu.path)
    source = loaded.sources.get(PATH_FIELD)
    if written.is_absolute() or source is None:  # given on the command line: absolute already
        return written, str(written)
    file, line = source
    # the writer's folder, from the top file's real folder (the shown names are joined the same way)
    folder = loaded.base_dir / os.path.relpath(os.path.dirname(file) or ".", os.path.dirname(str(loaded.path)) or ".")
    return (folder / written).resolve(), f"{file}:{line}: plant.fmu.path '{written}'"


def with_plant(loaded: LoadedScenario, choice: str) -> LoadedScenario:
    """``--plant python``, ``--plant fmu`` (the scenario's FMU) or ``--plant fmu:PATH`` (that file, the
    scenario's variable mapping if it has one)."""
    plant = loaded.scenario.plant
    kind, _, path = choice.partition(":")
    if kind == "python" and not path:
        update = {"kind": "python"}
    elif kind == "fmu" and path:
        if Path(path).is_dir():
            raise HilError(f"--plant: '{path}' is a folder, not an FMU file (an FMU is one zip file)")
        if not Path(path).is_file():
            raise HilError(f"--plant: no such file '{path}'")
        fmu = (plant.fmu or FmuSpec(path=path)).model_copy(update={"path": str(Path(path).resolve())})
        update = {"kind": "fmu", "fmu": fmu}
    elif kind == "fmu" and plant.fmu is not None:
        update = {"kind": "fmu"}
    elif kind == "fmu":
        raise HilError("--plant fmu: the scenario has no plant.fmu section; give the file: --plant fmu:PATH")
    else:
        raise HilError(f"--plant: '{choice}' is not 'python', 'fmu' or 'fmu:PATH'")
    scenario = loaded.scenario.model_copy(update={"plant": plant.model_copy(update=update)})
    return replace(loaded, scenario=scenario)
