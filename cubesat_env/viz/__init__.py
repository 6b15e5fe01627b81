"""Visualisation of rollouts (optional extra ``pip install 'cubesat-env[viz]'``).

:mod:`cubesat_env.viz.rerun_log`: rerun recordings (3D scene in ECI and time series).
"""
