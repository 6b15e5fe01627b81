"""The package list (everything else is in pyproject.toml): cubesat_env and agents with their
subpackages and data folders, plus ``cubesat_env.configs``: the repository's configs/
directory installed as package data (mapped in ``[tool.setuptools.package-dir]``), which
``packages.find`` cannot list."""

from setuptools import find_namespace_packages, setup

NOT_CODE = ["*__pycache__*"]
code = find_namespace_packages(include=["cubesat_env", "cubesat_env.*", "agents", "agents.*"],
                               exclude=NOT_CODE)
configs = ["cubesat_env.configs"] + [f"cubesat_env.configs.{p}" for p in
                                     find_namespace_packages("configs", exclude=NOT_CODE)]
setup(packages=code + configs)
