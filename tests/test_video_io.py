"""matcal.video.io: streaming, timestamps, dropped/duplicated frames, bad files."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from matcal.errors import InputError
from matcal.video.io import Frame, open_media


def _frame(i, size=(96, 64)):
    """A frame whose mean grey level encodes its index (so order can be checked)."""
    img = np.full((size[1], size[0], 3), 10 + 3 * i, np.uint8)
    cv2.putText(img, str(i), (5, 40), cv2.FONT_HERSHEY_SIMPLEX, 1.0, (255, 255, 255), 2)
    return img


def _write_video(path, n, fps=60.0, size=(96, 64)):
    wr = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    assert wr.isOpened()
    for i in range(n):
        wr.write(_frame(i, size))
    wr.release()


@pytest.mark.parametrize("fps", [30.0, 60.0])
def test_video_streams_frames_with_timestamps(tmp_path, fps):
    p = tmp_path / "v.avi"
    _write_video(p, 25, fps)
    r = open_media(p)
    assert r.kind == "video" and r.size == (96, 64) and r.fps == pytest.approx(fps)
    assert r.n_frames == 25
    frames = list(r)
    assert [f.index for f in frames] == list(range(25))
    t = np.array([f.t_s for f in frames])
    np.testing.assert_allclose(t, np.arange(25) / fps, atol=1e-6)
    assert all(isinstance(f, Frame) and f.image.dtype == np.uint8 and f.image.shape == (64, 96, 3)
               for f in frames)
    # frame content follows the order written (grey level grows with the index)
    lv = [float(np.median(f.image)) for f in frames]
    assert np.all(np.diff(lv) > 0)
    assert r.report.ok and r.report.n_read == 25


def test_reader_is_a_generator_not_a_list(tmp_path):
    p = tmp_path / "v.avi"
    _write_video(p, 10)
    it = iter(open_media(p))
    assert next(it).index == 0 and next(it).index == 1   # lazily decoded


def test_image_and_sequence(tmp_path):
    for i in range(4):
        cv2.imwrite(str(tmp_path / f"f{i:03d}.png"), _frame(i))
    one = open_media(tmp_path / "f002.png")
    assert one.kind == "image" and one.n_frames == 1
    assert np.array_equal(one.first().image, _frame(2))
    seq = open_media(tmp_path, fps=20)
    assert seq.kind == "sequence" and seq.n_frames == 4 and seq.size == (96, 64)
    assert [f.t_s for f in seq] == pytest.approx([0, 0.05, 0.1, 0.15])
    glob = open_media(str(tmp_path / "f00[13].png"))
    assert [np.array_equal(f.image, _frame(k)) for f, k in zip(glob, (1, 3))] == [True, True]


def test_gap_and_repeat_detection():
    from matcal.video.io import MediaReader, TimingReport
    rep = TimingReport(source="container")
    t = [0, 1, 2, 4, 4, 5]          # one frame missing after index 2, index 4 repeats 3
    for i in range(1, len(t)):
        MediaReader._check_gap(i, (t[i] - t[i - 1]) / 60, 1 / 60, rep)
    assert rep.dropped == [2] and rep.duplicated == [4] and not rep.ok


@pytest.mark.parametrize("content, name, match", [
    (None, "missing.mp4", "not found"),
    (b"", "empty.mp4", "empty"),
    (b"this is not a video at all" * 20, "text.mp4", "not a video"),
    (b"\x89PNG\r\n\x1a\n garbage", "bad.png", "cannot read image"),
])
def test_bad_files_raise_input_error(tmp_path, content, name, match):
    p = tmp_path / name
    if content is not None:
        p.write_bytes(content)
    with pytest.raises(InputError, match=match):
        open_media(p)


def test_truncated_video_and_empty_dir(tmp_path):
    p = tmp_path / "v.avi"
    _write_video(p, 10)
    bad = tmp_path / "cut.avi"
    bad.write_bytes(p.read_bytes()[:300])      # header only, no decodable frame
    with pytest.raises(InputError):
        list(open_media(bad))
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no image"):
        open_media(tmp_path / "empty")
    with pytest.raises(InputError, match="no image matches"):
        open_media(str(tmp_path / "nothing*.png"))


def test_mean_frame(tmp_path):
    from matcal.video.io import mean_frame
    p = tmp_path / "v.avi"
    _write_video(p, 6)
    frames = [f.image.astype(float) for f in open_media(p)]
    m = mean_frame(open_media(p), max_frames=4)
    assert m.dtype == np.uint8
    assert np.abs(m - np.mean(frames[:4], axis=0)).max() <= 0.5 + 1e-9


@pytest.mark.parametrize("cut", [20000, 0])
def test_corrupt_video_is_matcal_one_line_only(tmp_path, cut):
    """A cut-off MP4 (no moov atom) / random bytes: the decoders' own lines (FFmpeg 'moov atom
    not found', OpenCV 'WARN ... cap.cpp') stay off stderr; the CLI prints one line, its own."""
    import subprocess
    import sys

    from conftest import DATA, REPO
    p = tmp_path / "corrupt.mp4"
    p.write_bytes((DATA / "moldstar30_decay95.mp4").read_bytes()[:cut] if cut
                  else np.random.default_rng(0).bytes(3000))
    r = subprocess.run([sys.executable, "-m", "matcal", "fit-damping", str(p), "--specimen",
                        str(DATA / "specimens/moldstar30_decay95.toml"), "--E", "1e6", "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, cwd=REPO)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("matcal: error: cannot open") and "corrupt.mp4" in lines[0]


def test_decoder_words_go_to_the_debug_log(tmp_path, capfd, caplog):
    import logging
    p = tmp_path / "junk.mp4"
    p.write_bytes(np.random.default_rng(1).bytes(3000))
    with caplog.at_level(logging.DEBUG, logger="matcal.video.io"):
        with pytest.raises(InputError, match="not a video"):
            open_media(p)
    assert capfd.readouterr().err == ""
    assert any("decoder said" in r.getMessage() for r in caplog.records)
