"""Messages name what the user gave: the field or option, not a derived quantity;
the boolean table; settings checked against their field's type."""

import math

import pytest

from model import PowerCurve, VerenikiParams
from model.validation import BOOL_WORDS, check_settings, coerce_setting, parse_bool
from ocp.classical.mbpid import MBPIDConfig


def test_added_mass_coefficient_is_named_not_m_a_paper():
    with pytest.raises(ValueError, match=r"^C_a=1e\+09 is not allowed"):
        VerenikiParams(C_a=1e9)


def test_the_default_added_mass_is_named_when_it_alone_is_given():
    with pytest.raises(ValueError, match=r"^m_a_paper=-1e\+07"):
        VerenikiParams(m_a_paper=-1e7)


def test_replace_with_an_unknown_field_is_a_value_error_listing_the_fields():
    with pytest.raises(ValueError, match="'bogus' is not a parameter.*I_zz"):
        VerenikiParams().replace(bogus=1)
    assert VerenikiParams().replace(C_d=0.9).C_d == 0.9


def test_a_huge_mass_factor_names_mass_factor():
    with pytest.raises(ValueError, match="mass_factor=1e\\+300"):
        VerenikiParams().with_mass_factor(1e300)


def test_a_binary_power_curve_is_a_named_value_error(tmp_path):
    p = tmp_path / "curve.csv"
    p.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ValueError, match="power_curve=.*not a text CSV file.*0xff"):
        PowerCurve(p)


def test_an_unreadable_power_curve_is_a_named_value_error(tmp_path, monkeypatch):
    p = tmp_path / "curve.csv"
    p.write_text("thrust_N,power_W\n")

    def denied(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(type(p), "read_text", denied)
    with pytest.raises(ValueError, match="power_curve=.*cannot be read.*Permission denied"):
        PowerCurve(p)


@pytest.mark.parametrize("word,value", sorted(BOOL_WORDS.items()))
def test_the_boolean_table(word, value):
    assert parse_bool("parasitic", word.upper()) is value
    assert coerce_setting(MBPIDConfig, "parasitic", word) is value


@pytest.mark.parametrize("bad", ["maybe", 2, 2.0, -1, 0.5, "", None, "truee", [1]])
def test_anything_else_is_not_a_boolean(bad):
    with pytest.raises(ValueError, match="parasitic=.* is not a boolean"):
        coerce_setting(MBPIDConfig, "parasitic", bad)


def test_number_fields_refuse_text_and_other_fields_are_left_alone():
    with pytest.raises(ValueError, match="dt='fast' is not a number"):
        coerce_setting(MBPIDConfig, "dt", "fast")
    assert coerce_setting(MBPIDConfig, "dt", 0.1) == 0.1
    assert coerce_setting(MBPIDConfig, "allocation", "qp") == "qp"
    assert coerce_setting(MBPIDConfig, "not_a_field", "x") == "x"
    assert check_settings(MBPIDConfig, {"parasitic": "off", "dt": 0.1}) == {"parasitic": False,
                                                                              "dt": 0.1}
    assert math.isclose(coerce_setting(MBPIDConfig, "dt", 1), 1)
