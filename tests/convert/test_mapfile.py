"""MAP.toml: a good map read, and each kind of bad map refused as a configuration error (exit 2) naming the file
and the key."""
import pytest

from pipeline.convert.mapfile import ImportMapError, load_map
from pipeline.errors import EXIT_USAGE

GOOD = """
[metadata]
flight = 12
aircraft = "lca-like"

[time]
from = "t"
unit = "ms"

[channels.stick_pitch]
from = "stick"
unit = "percent"
full_scale = 1.5
[channels.p1_deg]
from = "p1"
unit = "rad"
[channels.p2_deg]
from = "p2"
unit = "deg"
sign = -1
[channels.q_dps]
from = "q"
unit = "rad/s"
[channels.nz_g]
from = "az"
unit = "m/s²"
sign = -1
offset = 0.0
[channels.mach]
from = "tas"
unit = "kt"
[channels.alt_ft]
from = "hp"
unit = "m"
scale = 1.0
[channels.gear_down]
value = false
"""


def _write(tmp_path, text):
    p = tmp_path / "map.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_a_good_map(tmp_path):
    m = load_map(_write(tmp_path, GOOD))
    assert (m.time.from_, m.time.unit, m.time.jitter, m.metadata.flight) == ("t", "ms", 0.25, 12)
    assert m.channel("q_dps").unit == "rad/s" and m.channel("nz_g").sign == -1
    assert m.channel("gear_down").value is False and m.channel("stick_pitch").full_scale == 1.5


@pytest.mark.parametrize("change, key, words", [
    (("unit = \"rad/s\"", "unit = \"rad\""), "channels.q_dps.unit", "'rad' is a unit of angle"),
    (("unit = \"rad/s\"", "unit = \"furlong/s\""), "channels.q_dps.unit", "unknown unit 'furlong/s'"),
    (("full_scale = 1.5\n", ""), "channels.stick_pitch.unit", "needs 'full_scale'"),
    (("sign = -1\noffset", "sign = 2\noffset"), "channels.nz_g.sign", "sign"),
    (("scale = 1.0", "scale = 0.0"), "channels.alt_ft.scale", "'scale' must be a finite number other than 0"),
    (("[channels.q_dps]\nfrom = \"q\"\n", "[channels.q_dps]\n"), "channels.q_dps.from", "missing key 'from'"),
    (("from = \"p1\"\nunit = \"rad\"", "from = \"p1\""), "channels.p1_deg.unit", "missing key 'unit'"),
    (("unit = \"ms\"", "unit = \"minutes\""), "time.unit", "time"),
    (("scale = 1.0", "scael = 1.0"), "channels.alt_ft.scael", "did you mean 'channels.alt_ft.scale'"),
    (("[channels.gear_down]\nvalue = false", "[channels.gear_down]\nvalue = false\nfrom = \"g\""),
     "channels.gear_down.value", "'value' stands instead of 'from'"),
    (("[channels.mach]\nfrom = \"tas\"\nunit = \"kt\"", "[channels.mach]\nvalue = true"), "channels.mach.value",
     "gear_down only"),
])
def test_bad_maps_name_file_and_key(tmp_path, change, key, words):
    assert change[0] in GOOD
    p = _write(tmp_path, GOOD.replace(change[0], change[1], 1))
    with pytest.raises(ImportMapError) as e:
        load_map(p)
    assert str(p) in str(e.value) and words in str(e.value), str(e.value)
    assert e.value.key == key or key.startswith(str(e.value.key)), (e.value.key, str(e.value))
    assert e.value.exit_code == EXIT_USAGE


def test_a_missing_channel_table_and_a_missing_file(tmp_path):
    p = _write(tmp_path, GOOD.replace("[channels.q_dps]\nfrom = \"q\"\nunit = \"rad/s\"\n", ""))
    with pytest.raises(ImportMapError, match="q_dps"):
        load_map(p)
    with pytest.raises(ImportMapError, match="not found"):
        load_map(tmp_path / "nothing.toml")
    with pytest.raises(ImportMapError, match="not valid TOML"):
        load_map(_write(tmp_path, "[time\n"))
