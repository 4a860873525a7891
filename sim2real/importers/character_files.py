"""The files of an imported character folder, checked, then written atomically.

``models/<name>/`` gets ``<name>.xml`` (the model), ``scene.xml`` (floor, light,
physics options; includes the model) and ``task.toml`` (a skeleton in the bundled
characters' schema: an FDC controller and the ``walk`` fitness). Before anything is
written the three are staged in a temporary folder beside the target and loaded the
way ``sim2real anneal`` loads a character, so a folder that would not load is never
written; then each file replaces its target with one rename.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from sim2real.errors import ConfigError

SCENE_TEMPLATE = """\
<!-- {name} on flat ground. Terrain variants (rough, obstacles) are added to this
     scene's worldbody with MjSpec by sim2real.sim.terrain; see task.toml. -->
<mujoco model="{name} scene">
  <include file="{name}.xml"/>

  <option timestep="0.002" integrator="implicitfast"/>

  <statistic center="0 0 0.1" extent="0.6"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-20" offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
      height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
      reflectance="0.2"/>
  </asset>

  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane"
      friction="1.0 0.005 0.0001"/>
  </worldbody>
</mujoco>
"""

TASK_TEMPLATE = """\
# {name}: what to anneal, how to score it and on what ground. A skeleton written by
# `sim2real import-x3d` from {source}; tune it (it is not rewritten unless --force).
# Units: SI (s, m, rad, Hz). Read by sim2real.config; every key is checked.

[character]
name = "{name}"
scene = "scene.xml"       # the model file is included by the scene
model = "{name}.xml"      # hashed into policy files (model_sha256)
root_body = "{root}"      # its heading (local x axis) and displacement score the episode
home_keyframe = "home"    # every episode starts here

[control]
control_dt = 0.02         # s (50 Hz); targets are held between control steps
sim_dt = 0.002            # s; physics step, must divide control_dt

[episode]
seconds = 10.0            # s

[controller]
type = "fdc"              # target(t) = offset + sum_k a_k sin(2 pi k f t + phi_k)
harmonics = 2             # K
frequency_hz = 1.5        # f
anneal_frequency = false  # true: f becomes one more annealed parameter
frequency_range_hz = [0.5, 3.0]
init_amplitude = 0.1      # rad; initial amplitudes are drawn in [0, init_amplitude]

[anneal]
t_initial = 1.0
t_final = 0.001
rate = 0.9998             # T <- rate * T each iteration: 34,536 iterations by default
moves_per_iteration = 4   # M parameters perturbed per iteration
fitness_scale = 0.05      # m; s in the Metropolis rule exp(delta / (T * s))

# k per parameter group: each move is d = r * k * (T + 1), r uniform in [-1, 1]
[anneal.step]
offset = 0.05             # rad
amplitude = 0.05          # rad
phase = 0.4               # rad
frequency = 0.05          # Hz

[fitness]
type = "walk"             # forward distance minus sideways drift, minus a flip penalty
lateral_penalty = 0.5     # fitness lost per m of sideways drift
flip_penalty = 2.0        # fitness lost (m) by an episode in which the body turns over
flip_up_z = 0.0           # the body counts as flipped when its up axis' z drops below this

[evaluate]
init_noise_rad = 0.02     # trials start from home plus uniform joint noise of this size

[terrain.rough]
bumps = 1400              # spheres buried in the floor, laid out from the seed
area = [8.0, 4.0]         # m, x and y extent of the patch
center = [3.0, 0.0]       # m; the character starts at the origin facing +x
radius = [0.03, 0.08]     # m
height = [0.005, 0.02]    # m, how far each bump sticks out above the floor

[terrain.obstacles]
boxes = 70
spheres = 45
area = [8.0, 4.0]         # m
center = [3.0, 0.0]       # m
clear_radius = 0.3        # m around the start kept free
box_size = [0.02, 0.06]   # m, half sizes
box_height = [0.01, 0.03] # m, half heights
sphere_radius = [0.02, 0.05]
sphere_height = [0.01, 0.03] # m above the floor
"""


def character_files(name: str, model_xml: str, root_body: str, source: str) -> dict[str, str]:
    """File name -> text of a character folder: the model, its scene, a task skeleton."""
    return {
        f"{name}.xml": model_xml,
        "scene.xml": SCENE_TEMPLATE.format(name=name),
        "task.toml": TASK_TEMPLATE.format(name=name, root=root_body, source=source),
    }


def write_character(out: Path, files: dict[str, str], force: bool) -> list[Path]:
    """Check that ``files`` load as a character, then write them into ``out`` atomically.

    Only the files in ``files`` are touched; others in ``out`` stay. A folder missing
    from ``files`` (e.g. when only the model is re-imported) is completed from ``out``
    for the check.

    Raises:
        ConfigError: ``out`` already has one of the files and ``force`` is false, or the
            files do not load as a character (nothing is written then).
    """
    out = Path(out)
    existing = [n for n in files if (out / n).exists()]
    if existing and not force:
        raise ConfigError(
            f"{out}: already has {', '.join(existing)}; pass --force to replace "
            f"{'it' if len(existing) == 1 else 'them'}, or choose another -o folder"
        )
    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".import-", dir=out))
    try:
        for file in ("task.toml", "scene.xml"):
            if file not in files and (out / file).is_file():
                shutil.copy2(out / file, staging / file)
        for file, text in files.items():
            (staging / file).write_text(text, encoding="utf-8")
        _check_loads(staging, out)
        written = []
        for file in files:
            target = out / file
            os.replace(staging / file, target)
            written.append(target)
        return written
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _check_loads(folder: Path, out: Path) -> None:
    """Load the staged folder as ``sim2real anneal`` would; errors name the real files."""
    from sim2real.config import load_task
    from sim2real.controllers.registry import controller_config
    from sim2real.sim.scene import load_scene

    if not (folder / "task.toml").is_file():
        return  # a model written alone into a folder without a task: compiled already
    try:
        task = load_task(folder, check_controller=controller_config)
        load_scene(task)
    except ConfigError as exc:
        message = str(exc).replace(str(folder), str(out))
        raise ConfigError(f"the imported character does not load: {message}") from exc
