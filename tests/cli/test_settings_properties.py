"""Property-based tests of the settings parser: whatever text a user types after
``--set KEY=``, the parser returns a value or raises ValueError, never anything else; numbers
and the boolean words round-trip."""

import math

from hypothesis import given
from hypothesis import strategies as st

from model.validation import BOOL_WORDS, parse_bool
from ocp.interface import parse_setting_value

finite = st.floats(allow_nan=False, allow_infinity=False)


@given(st.text())
def test_any_text_gives_a_value_or_a_value_error(text):
    try:
        v = parse_setting_value(text)
    except ValueError:
        return
    assert isinstance(v, (bool, float, tuple, str))
    if isinstance(v, float):
        assert math.isfinite(v)


@given(finite)
def test_numbers_round_trip(x):
    assert parse_setting_value(repr(x)) == x


@given(st.lists(finite, min_size=2, max_size=6))
def test_number_lists_round_trip(xs):
    assert parse_setting_value(",".join(map(repr, xs))) == tuple(xs)


@given(st.sampled_from(sorted(BOOL_WORDS)), st.randoms())
def test_boolean_words_in_any_case(word, rnd):
    mixed = "".join(c.upper() if rnd.random() < 0.5 else c for c in word)
    assert parse_bool("parasitic", mixed) is BOOL_WORDS[word]
    v = parse_setting_value(mixed)
    # 1 and 0 stay numbers (a number field takes them); a boolean field converts them
    assert v == (float(word) if word in ("0", "1") else BOOL_WORDS[word])
    assert parse_bool("parasitic", v) is BOOL_WORDS[word]


@given(st.text())
def test_parse_bool_takes_only_the_table(text):
    try:
        v = parse_bool("parasitic", text)
    except ValueError as exc:
        assert "parasitic" in str(exc)
        assert text.strip().lower() not in BOOL_WORDS
        return
    assert v is BOOL_WORDS[text.strip().lower()]
