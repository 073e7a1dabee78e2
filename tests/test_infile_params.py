"""The .in parser and parameter resolution (--set > .in > header > default)."""
import numpy as np
import pytest

from phantomeos_cli.eos import get_model
from phantomeos_cli.errors import ParameterError
from phantomeos_cli.io.infile import infile_for_dump, parse_hhhmm, parse_infile_text, parse_logical
from phantomeos_cli.params import parse_set_options, resolve

IN_TEXT = """# Runtime options file for Phantom
# job name
             logfile =  disc02.log    ! file to which output is directed
            twallmax =      000:00    ! maximum wall time (hhh:mm, 000:00=ignore)
                tolv =   1.000E-02    ! tolerance
      disc_viscosity =           T    ! use cs
                ieos =           3    ! eqn of state
                  mu =       2.381
               dtmax = 1.0d-1 ! Fortran d exponent
"""


def test_parse_infile():
    d = parse_infile_text(IN_TEXT)
    assert d["ieos"] == "3" and d["mu"] == "2.381" and d["tolv"] == "1.000E-02"
    assert d["logfile"] == "disc02.log" and parse_logical(d["disc_viscosity"]) is True
    assert parse_hhhmm(d["twallmax"]) == 0.0 and parse_hhhmm("001:30") == 5400.0
    assert "# job name" not in d


def test_parse_infile_bad_line_names_file_and_line():
    with pytest.raises(ParameterError, match=r"run.in:2"):
        parse_infile_text("ieos = 3\nthis line has no equals\n", "run.in")


def test_infile_for_dump(tmp_path):
    (tmp_path / "disc.in").write_text("ieos = 3\n")
    for name in ("disc_00100", "disc_00100.h5", "disc_12", "disc_final"):
        assert infile_for_dump(tmp_path / name) == tmp_path / "disc.in"
    assert infile_for_dump(tmp_path / "star_00001") is None


def test_resolution_priority_and_sources():
    model = get_model(3)
    header = {"RK2": 1.5e-3, "qfacdisc": 0.25, "cs_min": 0.0}
    infile = {"mu": "2.0"}
    p = resolve(model, header=header, infile=infile, overrides={"cs_min": "0.01"})
    assert p.polyk == pytest.approx(1e-3, rel=1e-15) and p.sources["polyk"] == "header"
    assert p.mu == 2.0 and p.sources["mu"] == ".in"
    assert p.cs_min == 0.01 and p.sources["cs_min"] == "--set"
    p = resolve(model, header={"RK2": 1.5e-3})
    assert p.qfacdisc == 0.75 and p.sources["qfacdisc"] == "default"
    assert p.mu == 2.381 and p.sources["mu"] == "default"


def test_polyk_is_two_thirds_rk2_as_phantom():
    p = resolve(get_model(1), header={"RK2": 5.97005511321833156e-03})
    assert p.polyk == (2.0 / 3.0) * 5.97005511321833156e-03


def test_set_parsing_and_errors():
    assert parse_set_options(["mu=0.6", " gamma = 1.4 "]) == {"mu": "0.6", "gamma": "1.4"}
    with pytest.raises(ParameterError, match="NAME=VALUE"):
        parse_set_options(["mu"])
    with pytest.raises(ParameterError, match="not a valid float"):
        resolve(get_model(1), header={"RK2": 1.0}, overrides={"mu": "abc"})
    with pytest.raises(ParameterError, match="below its minimum"):
        resolve(get_model(1), header={"RK2": 1.0}, overrides={"mu": "-1"})


def test_missing_required_parameter():
    with pytest.raises(ParameterError, match="polyk"):
        resolve(get_model(1), header={})


def test_per_particle_parameter_arrays_pass_through():
    p = resolve(get_model(2), header={"gamma": 1.4}, overrides={"mu": np.array([0.6, 1.2])})
    assert p.mu.shape == (2,) and "per_particle" in p.to_json()
