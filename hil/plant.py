"""Which plant a run uses: the fused Python ``FusedWorld``, or an FMU inside the readable ``World``.

``plant.kind`` (scenario) or ``hil run --plant`` decides; an FMU path is relative to the
scenario file that wrote it (like ``track.file``), or as given on the command line.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from device_models.world import World
from device_models.world_fused import FusedWorld
from hil.errors import HilError
from hil.model_params import fmu_params, model_errors, world_params
from hil.scenario import FmuSpec
from hil.scenario_loader import LoadedScenario

if TYPE_CHECKING:
    from device_models.track import Track

PATH_FIELD = ("plant", "fmu", "path")
RigWorld = FusedWorld | World  # what ``make_world`` gives: the same contract in both forms


def make_world(loaded: LoadedScenario, track: Track, offset_mm: float, rng: np.random.Generator) -> RigWorld:
    """The World of one run: ``FusedWorld`` for the Python plant, ``World`` around an ``FmuPlant``.

    A device model's error (``ModelError``) is raised as a ``HilError``."""
    scenario = loaded.scenario
    params = world_params(scenario)
    world: FusedWorld | World
    with model_errors():
        if scenario.plant.kind == "python":
            world = FusedWorld(params, track, offset_mm / 1000.0, rng)
        else:
            from device_models.fmu_plant import FmuPlant  # fmpy loads in ~0.2 s: only for runs that use it

            assert scenario.plant.fmu is not None  # kind "fmu" has its section (PlantSpec checks)
            path, shown = fmu_path(loaded)
            plant = FmuPlant(fmu_params(scenario.plant.fmu, scenario.plant, scenario.robot, str(path), shown),
                             params.dt_s)
            world = World(params, track, offset_mm / 1000.0, rng, plant=plant)
    return world


def fmu_path(loaded: LoadedScenario) -> tuple[Path, str]:
    """(the FMU file, how to name it in errors): relative paths from the folder of the file that wrote them."""
    fmu = loaded.scenario.plant.fmu
    assert fmu is not None  # only asked for a scenario whose plant has an FMU
    written = Path(fmu.path)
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
    update: dict[str, object]
    if kind == "python" and not path:
        update = {"kind": "python"}
    elif kind == "fmu" and path:
        if Path(path).is_dir():
            raise HilError(f"--plant: '{path}' is a folder, not an FMU file (an FMU is one zip file)")
        if not Path(path).is_file():
            raise HilError(f"--plant: no such file '{path}'")
        fmu = plant.fmu or FmuSpec.model_validate({"path": path})
        fmu = fmu.model_copy(update={"path": str(Path(path).resolve())})
        update = {"kind": "fmu", "fmu": fmu}
    elif kind == "fmu" and plant.fmu is not None:
        update = {"kind": "fmu"}
    elif kind == "fmu":
        raise HilError("--plant fmu: the scenario has no plant.fmu section; give the file: --plant fmu:PATH")
    else:
        raise HilError(f"--plant: '{choice}' is not 'python', 'fmu' or 'fmu:PATH'")
    scenario = loaded.scenario.model_copy(update={"plant": plant.model_copy(update=update)})
    return replace(loaded, scenario=scenario)
