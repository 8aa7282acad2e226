"""``pipeinspect verify``'s own flags, given nonsense: one error line, exit 2, never an internal error."""

from __future__ import annotations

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
