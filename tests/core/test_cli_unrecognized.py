"""An unknown option is reported with the usage of the subcommand it was given to."""

from __future__ import annotations

import pytest

from smhw.cli import main


@pytest.mark.parametrize(
    ("argv", "usage"),
    [
        (["play", "reach.toml", "--config", "signer", "--bogus"], "usage: smhw play "),
        (["walk", "biped", "--quiet"], "usage: smhw walk "),
        (["sim", "serve", "--servo", "1=xl430-w250", "--bogus"], "usage: smhw sim serve "),
        (["--bogus"], "usage: smhw [-h]"),
    ],
)
def test_unrecognized_arguments_show_the_subcommands_usage(
    argv: list[str], usage: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(usage), err
    name = usage.removeprefix("usage: ").split(" [")[0].strip()
    assert err.rstrip().endswith(f"{name}: error: unrecognized arguments: {argv[-1]}"), err
