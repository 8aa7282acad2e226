"""``pipeinspect verify``'s own flags, given nonsense: one error line, exit 2, never an internal error."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pipeinspect.cli import main


@pytest.mark.parametrize(("argv", "said"), [
    (["verify", "--tree", "no_such_module_here:f"], "cannot import 'no_such_module_here'"),
    (["verify", "--tree", "os:no_such_function"], "module 'os' has no function 'no_such_function'"),
    (["verify", "--tree", "os:path"], "'path' is a module, not a function"),
    (["verify", "--tree", "os:getcwd"], "'getcwd()' returned str, expected a tuple"),
    (["verify", "--probabilistic", "--calibration", "c.yaml"], "--calibration: applies with --campaign SPEC only"),
])
def test_verify_refuses_nonsense_in_one_line(argv: list[str], said: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and said in err[0], err


@pytest.mark.parametrize(("flag", "content", "said"), [
    ("--properties", b"p: G(caf\xe9)\n", "not UTF-8 text"),
    ("--properties", "p: G(true)\n".encode("utf-16"), "not UTF-8 text"),
    ("--properties", b"", "holds no properties"),
    ("--properties", b"p: G(x = " + b"9" * 5000 + b")\n", "a number of at most 18 digits"),
    ("--properties", None, "not a regular file"),
    ("--pctl", b"p: P=? [F " + b"(" * 5000 + b"true" + b")" * 5000 + b"]\n", "brackets nested 5001 deep"),
    ("--pctl", b"label x = failsafeFired\n", "holds no properties"),
    ("--pctl", None, "not a regular file"),
])
def test_verify_refuses_a_damaged_property_file_in_one_line(tmp_path: Path, flag: str, content: bytes | None, said: str,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "props"
    if content is None:
        os.mkfifo(path)  # reading it would block for ever
    else:
        path.write_bytes(content)
    argv = ["verify", "--toy", "--code-ticks", "0", "--no-replay", flag, str(path)] if flag == "--properties" else \
        ["verify", "--probabilistic", flag, str(path)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and err[0].startswith("error: ") and str(path) in err[0] and said in err[0], err
