"""Visualisation of rollouts (optional extra ``pip install 'cubesat-env[viz]'``).

:mod:`cubesat_env.viz.rerun_log`: rerun recordings (3D scene in ECI and time series).
"""

from .rerun_log import quat_bi_to_rerun_xyzw, record

__all__ = ["quat_bi_to_rerun_xyzw", "record"]
