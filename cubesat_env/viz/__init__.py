"""Visualisation of rollouts (optional extra ``pip install 'cubesat-env[viz]'``).

:mod:`cubesat_env.viz.rerun_log`: rerun recordings (3D scene in ECI and time series).
:mod:`cubesat_env.viz.frame`: the envs' rgb_array frames (Pillow); :mod:`cubesat_env.viz.window`:
their ``render_mode="human"`` window (matplotlib).
"""

from .rerun_log import quat_bi_to_rerun_xyzw, record

__all__ = ["quat_bi_to_rerun_xyzw", "record"]
