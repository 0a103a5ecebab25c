"""The Table 3.1 / 4.1 scripts run end to end in reduced form and write the figures."""

import pytest

from studies import table_3_1, table_4_1


def test_table_3_1_script(tmp_path, capsys):
    assert table_3_1.main(["--horizon", "3", "--variant", "baseline", "--rtol", "1e-6",
                           "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Controller A" in out and "15.79" in out
    pngs = sorted(p.name for p in (tmp_path / "baseline").glob("*.png"))
    assert pngs == ["fig3_3_theta.png", "fig3_4_error.png", "fig3_5_input.png",
                    "fig3_6_input_spectrum.png"]


def test_table_4_1_script(tmp_path, capsys):
    assert table_4_1.main(["--horizon", "2", "--detumble-horizon", "2", "--variant",
                           "baseline", "--rtol", "1e-6", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "10.47" in out and "below the bound" in out
    assert len(list((tmp_path / "baseline").glob("fig4_*.png"))) == 5


@pytest.mark.parametrize("mod", [table_3_1, table_4_1])
def test_help(mod, capsys):
    with pytest.raises(SystemExit) as ex:
        mod.main(["--help"])
    assert ex.value.code == 0
    assert "--horizon" in capsys.readouterr().out
