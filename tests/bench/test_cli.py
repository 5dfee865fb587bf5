"""ost-bench's argument errors name the option, the bad value and what is valid."""

from __future__ import annotations

import pytest

from baselines.bench.cli import main


@pytest.mark.parametrize(
    "argv,message",
    [
        (
            ["--suite", "standard", "--robots", "2"],
            "--suite cannot be combined with grid options (--robots)",
        ),
        (["--seeds", "5-2"], "--seeds: '5-2' is not an integer or a range A-B"),
        (["--seeds", "0,0"], "--seeds names a value twice"),
        (["--robots", "0"], "--robots must be >= 1"),
        (["--area", "ten"], "--area: 'ten' must be SIDE or WIDTHxHEIGHT"),
        (["--timeouts", "3"], "--timeouts: '3' must be auto or WAIT:BLOCKED"),
        (["--priority", "age"], "--priority: 'age' is not one of index, object-size"),
        (["--controllers", "hcp,best"], "unknown controller 'best'; valid: hcp"),
        (["--controllers", "nothing.ost"], "controller 'nothing.ost': no such script file"),
        (["--controllers", "none.zip"], "checkpoint 'none.zip': no such file"),
        (["--controllers", "hcp,hcp"], "controllers named twice: hcp"),
        (["--robots", "2", "--n-max", "3"], "grid scene n2-m8-k3"),
        (["--address", "1.2.3.4:6379"], "--address needs --backend ray"),
        (["--workers", "0"], "--workers must be >= 1"),
        (["--suite", "huge"], "invalid choice: 'huge'"),
        (["--backend", "mpi"], "invalid choice: 'mpi'"),
    ],
)
def test_bad_arguments_exit_2_with_a_clear_message(tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        main(["run", "--out", str(tmp_path), *argv])
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "records").exists()  # nothing written before the check


def test_report_of_a_folder_without_records_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["report", str(tmp_path)])
    assert "no records/ folder" in capsys.readouterr().err
