"""Bad coefficient stores: learner state, extreme JSON and files that are not stores at all.

Each gives one line naming the file and the key (or what is wrong with the file) and exit code 2,
never a traceback: learner state is checked field by field as ``load`` reads it back (1), JSON
nested too deeply or with integers too long or too large for a float (2), and a device, or a file
over ``json_input.MAX_JSON_BYTES``, is refused before it is read (3).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from rescue_des.errors import CoefficientsError
from rescue_des.police.coefficients import build_store, load_coefficients, save_coefficients
from rescue_des.police.learners.belbic import Belbic
from rescue_des.police.learners.prl import Prl
from tests.conftest import assert_one_line_error

LIMIT = 64 * 2**20  # json_input.MAX_JSON_BYTES: a store is a few KB


def belbic_state() -> dict:
    """A BELBIC state as a run leaves it: three Ep samples, a last decision, some updates."""
    learner = Belbic.fresh()
    learner.alpha[:] = [1.2, 0.9, 1, 1, 1, 1, 1.1, 1]
    learner.G_a[:] = 0.25
    learner.G_o[:] = -0.5
    learner.Pr, learner.ep, learner.ep_cycles = 2.4, [91.5, 93.0, 91.2], [57, 58, 59]
    learner.last_cycle, learner.folded, learner.updates, learner.value = 59, 58, 40, 16.7
    learner.chosen = learner.alpha * 0 + [9.3, 8.8, 9.3, 0, 0, 0, 5, 0]
    return learner.state()


def store_text(method: str, change=None) -> str:
    """The JSON of a two-police store of ``method``, police 0's state changed by ``change``."""
    state = {"belbic": belbic_state, "prl": lambda: Prl.fresh().state()}[method]
    police = {"0": state(), "1": state()}
    if change is not None:
        change(police["0"])
    return json.dumps(build_store({"method": method, "police": police}))  # Infinity and NaN as JSON writes them


def write(tmp_path: Path, text: str, name: str = "bad-store.json") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(path: Path, *needles: str) -> str:
    with pytest.raises(CoefficientsError) as err:
        load_coefficients(path)
    message = str(err.value)
    assert "\n" not in message and err.value.path == str(path), message
    for needle in (str(path), *needles):
        assert needle in message, message
    return message


# ---- 1. learner state --------------------------------------------------------------------------


def put(key: str, value):
    return lambda entry: entry.__setitem__(key, value)


def put_all(**values):
    return lambda entry: entry.update(values)


BAD_STATE = {
    "belbic Pr text": ("belbic", put("Pr", "x"), "'police.0.Pr': is 'x', expected a finite number"),
    "belbic Pr negative": ("belbic", put("Pr", -1.0), "'police.0.Pr': is -1.0, expected a finite number >= 0"),
    "belbic Pr NaN": ("belbic", put("Pr", float("nan")), "'police.0.Pr': is nan"),
    "belbic Pr huge int": ("belbic", put("Pr", 10**400), "'police.0.Pr': is an integer of 401 digits"),
    "belbic chosen short": ("belbic", put("chosen", [1, 2]), "'police.0.chosen': has 2 values, expected null or"),
    "belbic chosen text": ("belbic", put("chosen", "near"), "'police.0.chosen': is 'near'"),
    "belbic chosen above 10": ("belbic", put("chosen", [11.0] * 8), "'police.0.chosen[0]': is 11.0"),
    "belbic chosen Infinity": ("belbic", put("chosen", [1.0] * 7 + [float("inf")]), "'police.0.chosen[7]'"),
    "belbic ep int": ("belbic", put("ep", 5), "'police.0.ep': is 5, expected a list"),
    "belbic ep long": ("belbic", put_all(ep=[1.0] * 4, ep_cycles=[56, 57, 58, 59]), "'police.0.ep': has 4 values"),
    "belbic ep text": ("belbic", put("ep", [1.0, "a", 2.0]), "'police.0.ep[1]': is 'a'"),
    "belbic ep_cycles text": ("belbic", put_all(ep=[1.0], ep_cycles=["a"]), "'police.0.ep_cycles[0]': is 'a'"),
    "belbic ep_cycles float": ("belbic", put("ep_cycles", [57, 58.5, 59]), "'police.0.ep_cycles[1]': is 58.5"),
    "belbic ep_cycles repeat": ("belbic", put("ep_cycles", [57, 57, 59]), "'police.0.ep_cycles[1]': is 57"),
    "belbic ep_cycles late": ("belbic", put("ep_cycles", [57, 58, 60]), "'police.0.ep_cycles[2]': is 60"),
    "belbic ep_cycles huge": ("belbic", put("ep_cycles", [0, 10**400, 10**401]), "'police.0.ep_cycles[1]'"),
    "belbic ep_cycles fewer": ("belbic", put("ep_cycles", [58, 59]), "'police.0.ep_cycles': has 2 values but 'ep'"),
    "belbic ep without cycles": ("belbic", lambda e: e.pop("ep_cycles"), "'police.0.ep_cycles': has 0 values"),
    "belbic updates null": ("belbic", put("updates", None), "'police.0.updates': is null, expected an integer"),
    "belbic updates negative": ("belbic", put("updates", -1), "'police.0.updates': is -1"),
    "belbic updates bool": ("belbic", put("updates", True), "'police.0.updates': is true"),
    "belbic value list": ("belbic", put("value", [1]), "'police.0.value': is [1], expected a finite number"),
    "belbic value Infinity": ("belbic", put("value", float("-inf")), "'police.0.value': is -inf"),
    "belbic last_cycle text": ("belbic", put("last_cycle", "59"), "'police.0.last_cycle': is '59'"),
    "belbic folded far back": ("belbic", put("folded", -(10**9)), "'police.0.folded': is -1000000000"),
    "belbic gains huge int": ("belbic", put("G_o", [[10**400, 0, 0]] + [[0, 0, 0]] * 7), "'police.0.G_o'"),
    "prl updates text": ("prl", put("updates", "many"), "'police.0.updates': is 'many', expected an integer"),
    "prl updates float": ("prl", put("updates", 2.5), "'police.0.updates': is 2.5"),
}


@pytest.mark.parametrize("case", list(BAD_STATE))
def test_bad_learner_state_names_the_key(tmp_path, case):
    method, change, needle = BAD_STATE[case]
    refused(write(tmp_path, store_text(method, change)), f"key {needle}")


@pytest.mark.parametrize("method", ["belbic", "prl"])
def test_a_store_a_run_leaves_still_loads_and_restores_exactly(tmp_path, method):
    """The checks refuse only what a learner cannot restore: a full state passes and round-trips."""
    path = write(tmp_path, store_text(method), "good.json")
    stored = load_coefficients(path)["police"]["0"]
    learner = {"belbic": Belbic.fresh, "prl": Prl.fresh}[method]()
    learner.load(stored)
    assert learner.state() == stored
    minimal = write(tmp_path, store_text(method, lambda e: [e.pop(k) for k in list(e) if k not in ("alpha",)]))
    assert load_coefficients(minimal)["police"]["0"] == {"alpha": stored["alpha"]}  # the rest starts fresh


def test_the_run_command_refuses_bad_learner_state_in_one_line(cli, tmp_path):
    write(tmp_path, store_text("belbic", put("chosen", [1, 2])), "b_bad.json")
    args = ("run", "--cycles", "5", "--police", "belbic", "--coefficients", "b_bad.json", "--no-record")
    assert_one_line_error(cli(*args), "b_bad.json", "key 'police.0.chosen'")
    write(tmp_path, store_text("prl", put("updates", "many")), "p_bad.json")
    args = ("run", "--cycles", "5", "--police", "prl", "--coefficients", "p_bad.json", "--no-record")
    assert_one_line_error(cli(*args), "p_bad.json", "key 'police.0.updates'")


# ---- 2. extreme JSON ---------------------------------------------------------------------------


@pytest.mark.parametrize("text", ["[" * 100_000, '{"police": ' + '{"0": ' * 100_000])
def test_json_nested_too_deeply_is_not_valid_json(tmp_path, text):
    refused(write(tmp_path, text), "not valid JSON", "nested too deeply")


def test_an_integer_too_long_to_read_names_its_key(tmp_path):
    digits = "9" * 5000
    refused(write(tmp_path, '{"format": "rescue_des.coefficients", "version": ' + digits + "}"), "key 'version'")
    text = store_text("prl").replace('"alpha": [1.0', '"alpha": [-' + digits, 1)
    message = refused(write(tmp_path, text), "key 'police.0.alpha[0]'", "an integer of 5000 digits")
    assert "finite number" in message


def test_an_integer_too_large_for_a_float_names_its_key(tmp_path):
    text = store_text("prl", lambda e: e["alpha"].__setitem__(3, 10**400))  # json.dumps writes it out whole
    message = refused(write(tmp_path, text), "key 'police.0.alpha[3]'", "an integer of 401 digits")
    assert "finite number" in message


def test_saving_a_huge_integer_names_its_key(tmp_path):
    data = {"method": "prl", "police": {"0": {**Prl.fresh().state(), "alpha": [10**5000] + [1.0] * 7}}}
    with pytest.raises(CoefficientsError, match=r"key 'police\.0\.alpha\[0\]': is an integer too long to print"):
        save_coefficients(tmp_path / "out.json", data)
    assert not (tmp_path / "out.json").exists()


def test_text_that_is_not_utf8_gives_the_byte_offset(tmp_path):
    path = tmp_path / "latin.json"
    path.write_bytes(b'{"format": "caf\xe9"}')
    refused(path, "byte offset 15", "not UTF-8")


# ---- 3. files that are not stores ----------------------------------------------------------------


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path):
    path = tmp_path / "huge.json"
    with path.open("wb") as f:
        f.truncate(LIMIT + 1)  # sparse: no disk, and nothing to read if it is refused unread
    refused(path, "larger than the 64 MiB")


def test_the_landscape_refuses_bad_stores_in_one_line(cli, tmp_path):
    write(tmp_path, store_text("prl", lambda e: e["alpha"].__setitem__(0, 10**400)), "p_bad.json")
    line = assert_one_line_error(cli("landscape", "virtual_city", "--store", "p_bad.json", "--out", "ls"), "p_bad.json")
    assert "key 'police.0.alpha[0]'" in line
    with (tmp_path / "big.json").open("wb") as f:
        f.truncate(LIMIT + 1)
    assert_one_line_error(cli("landscape", "virtual_city", "--store", "big.json", "--out", "ls"), "big.json", "64 MiB")
    assert not (tmp_path / "ls").exists()


def _limit_memory() -> None:
    """A child that reads a device for ever dies of MemoryError at 3 GB, not the machine."""
    resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full on this system")
def test_a_device_as_the_store_is_refused_before_it_is_read(tmp_path):
    """The reviewer's case: co/full.json -> /dev/full was read until the run was OOM-killed."""
    (tmp_path / "co").mkdir()
    (tmp_path / "co" / "full.json").symlink_to("/dev/full")
    args = ["run", "--cycles", "5", "--police", "prl", "--coefficients", "co/full.json", "--no-record"]
    proc = subprocess.run(
        [sys.executable, "-m", "rescue_des", *args],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
        preexec_fn=_limit_memory,
    )
    assert_one_line_error(proc, "co/full.json", "is a device, not a regular file")
