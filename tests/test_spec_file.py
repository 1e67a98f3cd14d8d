"""spec_file: a YAML path or a built-in spec name, one line otherwise."""

import pytest

from activeslam.config import builtin_spec_names, spec_file
from activeslam.errors import ConfigError


def test_a_path_wins_and_a_name_finds_the_built_in(tmp_path):
    (tmp_path / "a.yaml").write_text("x: 1\n")
    (tmp_path / "b.yaml").write_text("x: 2\n")
    assert builtin_spec_names(tmp_path) == ["a", "b"]
    assert spec_file("b", tmp_path) == tmp_path / "b.yaml"
    (tmp_path / "elsewhere").mkdir()
    mine = tmp_path / "elsewhere" / "mine.yaml"
    mine.write_text("x: 3\n")
    assert spec_file(str(mine), tmp_path) == mine
    with pytest.raises(
        ConfigError, match=r"nope: no such spec file \(built-in specs: \['a', 'b'\]\)"
    ):
        spec_file("nope", tmp_path)
