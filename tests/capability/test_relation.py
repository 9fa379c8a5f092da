"""The intensity relation: the shipped file, interpolation, Beaufort numbers, malformed files."""

import json
import math

import numpy as np
import pytest

from sim.study.capability import IntensityRelation, SeaState
from sim.study.capability.relation import DEFAULT_CURRENT_M_S

HEADER = "beaufort,wind_speed_m_s,hs_m,tp_s"


def _write(tmp_path, text, name="rel.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_shipped_relation_has_its_source_and_the_wmo_limits():
    r = IntensityRelation.named("pm")
    assert "WMO" in r.source and "Pierson-Moskowitz" in r.source and "DNV-ST-0111" in r.source
    assert r.beaufort_numbers == tuple(range(12))
    # the WMO upper limits of Beaufort 4 and 6 (15 kn = 7.9 m/s is also the paper's wind bound)
    assert r.wind_speed_m_s[4] == 7.9 and r.wind_speed_m_s[6] == 13.8
    assert r.max_wind_speed_m_s == 32.6
    assert r.current_speed_m_s == DEFAULT_CURRENT_M_S == 0.514


def test_rows_are_a_fully_developed_pierson_moskowitz_sea():
    r = IntensityRelation.named("pm")
    U = np.asarray(r.wind_speed_m_s)
    np.testing.assert_allclose(r.hs_m, 0.21 * U**2 / 9.81, atol=6e-4)
    np.testing.assert_allclose(r.tp_s, 2 * np.pi * U / (0.877 * 9.81), atol=6e-3)


def test_at_interpolates_between_rows_and_holds_below_the_first():
    r = IntensityRelation.named("pm")
    a, b = r.at(10.7), r.at(13.8)
    mid = r.at(0.5 * (10.7 + 13.8))
    assert mid.hs_m == pytest.approx(0.5 * (a.hs_m + b.hs_m))
    assert mid.tp_s == pytest.approx(0.5 * (a.tp_s + b.tp_s))
    assert r.at(0.0).hs_m == r.hs_m[0]
    assert isinstance(mid, SeaState) and mid.current_speed_m_s == r.current_speed_m_s
    with pytest.raises(ValueError, match="wind_speed_m_s"):
        r.at(-1.0)
    with pytest.raises(ValueError, match="wind_speed_m_s"):
        r.at(r.max_wind_speed_m_s + 1)


def test_beaufort_number_is_the_highest_row_held():
    r = IntensityRelation.named("pm")
    assert r.beaufort(13.8) == 6
    assert r.beaufort(13.79) == 5
    assert r.beaufort(17.0) == 6
    assert r.beaufort(0.1) == -1           # not even the calm row
    assert r.beaufort(100.0) == 11


def test_custom_file_and_current(tmp_path):
    p = _write(tmp_path, f"# my source\n{HEADER}\n3,1.0,0.1,2\n4,2.0,0.3,3\n")
    r = IntensityRelation.from_file(p, current_speed_m_s=0.2)
    assert r.source == "my source" and r.path == str(p)
    assert r.beaufort(1.5) == 3 and r.beaufort(0.5) == 2
    assert r.current_speed_m_s == 0.2
    with pytest.raises(ValueError, match="current_speed_m_s"):
        IntensityRelation.from_file(p, current_speed_m_s=-0.1)


@pytest.mark.parametrize("text,fragment", [
    ("1,2,3,4\n2,3,4,5\n", "line 1: the header"),
    (f"{HEADER}\n0,0.2,0,1\n", "at least 2 rows"),
    (f"{HEADER}\n0,0.2,0,1\n1,abc,0,1\n", "line 3: a row must be four numbers"),
    (f"{HEADER}\n0,0.2,0,1\n1,3,0\n", "line 3: a row must be four numbers"),
    (f"{HEADER}\n0,0.2,0,1\n2,3,0,1\n", "line 3: Beaufort number 2 does not follow 0"),
    (f"{HEADER}\n0,0.2,0,1\n# c\n1,0.1,0,1\n", "line 4: wind speed 0.1"),
    (f"{HEADER}\n0,0.2,0,1\n1,3,-1,1\n", "line 3: every value must be finite and >= 0"),
    (f"{HEADER}\n0,0.2,0,1\n1,3,nan,1\n", "line 3: every value must be finite"),
    (f"{HEADER}\n0.5,0.2,0,1\n1.5,3,0,1\n", "line 2: the Beaufort number 0.5 is not an integer"),
    ("# only comments\n", "no header"),
])
def test_malformed_file_names_the_file_and_line(tmp_path, text, fragment):
    p = _write(tmp_path, text)
    with pytest.raises(ValueError) as err:
        IntensityRelation.from_file(p)
    msg = str(err.value)
    assert msg.startswith(f"relation={str(p)!r}") and fragment in msg, msg


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        IntensityRelation.from_file(tmp_path / "nope.csv")
    p = tmp_path / "bin.csv"
    p.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ValueError, match="cannot be read as UTF-8"):
        IntensityRelation.from_file(p)


@pytest.mark.parametrize("field", ["wind_speed_m_s", "hs_m", "tp_s", "current_speed_m_s"])
@pytest.mark.parametrize("value", [-1.0, math.nan, "x"])
def test_sea_state_rejects_negative_intensities(field, value):
    kw = {"wind_speed_m_s": 1.0, "hs_m": 1.0, "tp_s": 5.0, "current_speed_m_s": 0.1, field: value}
    with pytest.raises(ValueError, match=field):
        SeaState(**kw)


#: DNV-ST-0111 (2021) Table 2-1, Beaufort 1-11: (Bf, wind [m/s], Hs [m], Tp [s], current [m/s]),
#: typed here from the standard's table as transcribed in DPCAP47's src/dpcap.c, independently of
#: the shipped file.
DNV_TABLE_2_1 = (
    (1, 1.5, 0.1, 3.5, 0.25), (2, 3.4, 0.4, 4.5, 0.50), (3, 5.4, 0.8, 5.5, 0.75),
    (4, 7.9, 1.3, 6.5, 0.75), (5, 10.7, 2.1, 7.5, 0.75), (6, 13.8, 3.1, 8.5, 0.75),
    (7, 17.1, 4.2, 9.0, 0.75), (8, 20.7, 5.7, 10.0, 0.75), (9, 24.4, 7.4, 10.5, 0.75),
    (10, 28.4, 9.5, 11.5, 0.75), (11, 32.6, 12.1, 12.0, 0.75),
)


def test_default_relation_is_dnv_table_2_1_with_its_current():
    r = IntensityRelation.default()
    assert r.path == "sim/data/dnv_st_0111_table_2_1.csv"     # not the install's path
    assert IntensityRelation.named("dnv") == r == IntensityRelation.named(None)
    assert "DNV-ST-0111" in r.source and "Table 2-1" in r.source and "dpcap.c" in r.source
    got = tuple(zip(r.beaufort_numbers, r.wind_speed_m_s, r.hs_m, r.tp_s, r.current_m_s,
                    strict=True))
    assert got == DNV_TABLE_2_1
    assert r.current_follows_table and r.current_speed_m_s is None


def test_current_follows_the_table_per_beaufort_number():
    r = IntensityRelation.default()
    for bf, wind, hs, tp, current in DNV_TABLE_2_1:
        s = r.at(wind)
        assert (s.hs_m, s.tp_s, s.current_speed_m_s) == pytest.approx((hs, tp, current)), bf
        assert r.beaufort(wind) == bf
    assert r.at(0.5 * (1.5 + 3.4)).current_speed_m_s == pytest.approx(0.375)   # interpolated
    assert r.at(0.0).current_speed_m_s == 0.25                                  # first row's
    assert r.describe()["current"] == "table"
    assert [row["current_m_s"] for row in r.describe()["rows"]] == [t[4] for t in DNV_TABLE_2_1]


def test_explicit_current_is_constant_even_with_a_current_column():
    r = IntensityRelation.named("dnv", current_speed_m_s=0.3)
    assert not r.current_follows_table
    assert {r.at(w).current_speed_m_s for w in (0.0, 2.0, 20.0)} == {0.3}
    assert r.describe()["current"] == "constant"
    pm = IntensityRelation.named("pm")               # no column: the paper's 1 kn, constant
    assert pm.current_speed_m_s == DEFAULT_CURRENT_M_S and not pm.current_follows_table
    with pytest.raises(ValueError, match="current_speed_m_s"):
        IntensityRelation.named("dnv", current_speed_m_s=1.01)
    assert IntensityRelation.named("dnv", current_speed_m_s=1.0).at(5.0).current_speed_m_s == 1.0


def test_unknown_relation_name_and_bad_current_column(tmp_path):
    with pytest.raises(ValueError, match=r"relation='dvn' is neither a shipped relation \(dnv, pm\)"):
        IntensityRelation.named("dvn")
    p = _write(tmp_path, f"{HEADER},current_m_s\n1,1,0.1,2,0.5\n2,2,0.3,3,1.5\n")
    with pytest.raises(ValueError, match="line 3: the current 1.5 m/s"):
        IntensityRelation.named(str(p))
    p = _write(tmp_path, f"{HEADER},current_m_s\n1,1,0.1,2,0.5\n2,2,0.3,3\n")
    with pytest.raises(ValueError, match="line 3: a row must be five numbers"):
        IntensityRelation.named(str(p))


@pytest.mark.parametrize("name,current", [("dnv", None), ("pm", None), ("pm", 0.3)])
def test_a_described_relation_reads_back_the_same(name, current):
    r = IntensityRelation.named(name, current)
    assert IntensityRelation.from_description(r.describe()) == r
    assert IntensityRelation.from_description(json.loads(json.dumps(r.describe()))) == r
