"""Segment override files: path, format, validation messages naming file and key."""
from pathlib import Path

import pytest

from pipeline.errors import SegmentOverrideError
from pipeline.io.overrides import load_overrides, override_path


def write(d: Path, text: str, flight=8) -> Path:
    p = override_path(flight, d)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    return p


def test_override_path():
    assert override_path(8, "configs/segments") == Path("configs/segments/flight_008.toml")
    assert override_path(123, Path("/x")) == Path("/x/flight_123.toml")


def test_the_overrides_directory_is_never_a_default():
    # no configuration read from the current directory unless the user named it
    import inspect

    from pipeline.estimate.segments.label import find_segments

    for f in (override_path, find_segments):
        assert inspect.signature(f).parameters["overrides_dir"].default is inspect.Parameter.empty, f.__name__


def test_valid_file_read_in_order(tmp_path):
    p = write(tmp_path, """
flight = 8
comment = "reviewed"

[[drop]]
name = "F8_seg1"

[[add]]
start_s = 175
end_s = 180.2
reason = "missed"

[[add]]
start_s = 190.0
end_s = 197.0
win_start_s = 188.0
""")
    ov = load_overrides(p, 8)
    assert ov == {"add": [{"start_s": 175, "end_s": 180.2, "reason": "missed"},
                          {"start_s": 190.0, "end_s": 197.0, "win_start_s": 188.0}],
                  "drop": [{"name": "F8_seg1"}], "retime": []}
    assert load_overrides(p) == ov  # without a flight number the 'flight' key is not compared


@pytest.mark.parametrize("text,match", [
    ("[[drop]]\nnmae = 'F8_seg1'\n", r"flight_008\.toml.*'drop\[0\]'.*nmae"),
    ("[[retime]]\nname = 'F8_seg1'\nstart_s = 20.0\n", r"flight_008\.toml: missing key 'retime\[0\]\.end_s'"),
    ("[[add]]\nstart_s = 30.0\nend_s = 'late'\n", r"flight_008\.toml: 'add\[0\]\.end_s' must be a finite number"),
    ("[[add]]\nstart_s = 30.0\nend_s = 29.0\n", r"flight_008\.toml: 'add\[0\]'.*end_s"),
    ("[[add]]\nstart_s = 30.0\nend_s = 37.0\nwin_start_s = 31.0\n", r"'add\[0\]\.win_start_s'"),
    ("[[ad]]\nstart_s = 30.0\n", r"flight_008\.toml: unknown key\(s\) ad"),
    ("flight = 7\n", r"flight_008\.toml: 'flight' = 7"),
    ("[[drop]\n", r"flight_008\.toml: not valid TOML"),
])
def test_invalid_file_named(tmp_path, text, match):
    p = write(tmp_path, text)
    with pytest.raises(SegmentOverrideError, match=match):
        load_overrides(p, 8)
