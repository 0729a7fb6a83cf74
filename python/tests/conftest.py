"""Shared fixtures: the repository paths, the Rust side's values (written by
``cargo run --release --manifest-path python/Cargo.toml -p tompc-python-fixtures``) and the
Pinocchio fixtures of ``multibody/tests/fixtures``."""

import json
import pathlib

import pytest

import tompc

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent.parent


@pytest.fixture(scope="session")
def repo() -> pathlib.Path:
    return REPO


@pytest.fixture(scope="session")
def rust_values() -> dict:
    path = HERE / "fixtures" / "rust_values.json"
    return json.loads(path.read_text())


@pytest.fixture(scope="session")
def pinocchio_panda() -> dict:
    path = REPO / "multibody" / "tests" / "fixtures" / "pinocchio_panda.json"
    return json.loads(path.read_text())


@pytest.fixture()
def panda() -> tompc.Model:
    return tompc.Model.panda()
