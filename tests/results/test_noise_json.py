"""noise.json's format: its reader and writer agree, and a foreign file is refused with a message."""
import json

import numpy as np
import pytest

from pipeline.errors import ResultsFileError
from pipeline.results.noise import NOISE_JSON, NoisePoint, noise_json, read_noise_json


def _point(flight: int, k: int) -> NoisePoint:
    f = np.linspace(0.1, 5.0, 7)
    return NoisePoint(flight=flight, segment=f"F{flight}_seg{k}", mach=0.5 + 0.01 * k, alt_ft=10000.0, gear_down=k == 2,
                      f_hz=f, s_qq=1e-4 / f, s_nn=2.8e-6 * f, s_qn_re=np.full(7, 1.23456789012e-6),
                      s_qn_im=np.array([np.nan, *np.ones(6)]))


def test_written_and_read_back_equal(tmp_path):
    points = [_point(6, 1), _point(6, 2), _point(10, 1)]
    b = noise_json(points)
    (tmp_path / NOISE_JSON).write_bytes(b)
    assert read_noise_json(tmp_path) == points
    assert noise_json(read_noise_json(tmp_path)) == b  # the same points, the same bytes
    doc = json.loads(b)
    assert doc[0]["s_qn_re"][0] == 1.2346e-06  # rounded to 10 decimals, as results.json rounds
    assert doc[0]["s_qn_im"][0] is None  # a missing number is null
    assert b.decode().splitlines()[1].startswith('{"flight": 6, "segment": "F6_seg1", "mach": 0.51,')
    assert noise_json([]) == b"[\n]\n" and json.loads(noise_json([])) == []


@pytest.mark.parametrize("text, why", [(None, "cannot be read"), ("not json", "not a noise file"),
                                       ('{"flight": 6}', "a JSON list is expected"),
                                       ('[{"flight": "six"}]', "not a noise file: '0.flight'")])
def test_a_missing_or_foreign_file_is_refused(tmp_path, text, why):
    if text is not None:
        (tmp_path / NOISE_JSON).write_text(text)
    with pytest.raises(ResultsFileError, match=why):
        read_noise_json(tmp_path)
