import json
import shutil

import cv2
import pytest

import vislandmark as vl
import vislandmark.cli
from vislandmark import synth
from vislandmark.apps import (
    RESULT_KEYS,
    RecognizerSpec,
    recognize_file,
    run_batch,
    scan_output,
)
from vislandmark.sources import SourceError, list_images, read_image

SCENES = ("lab", "fig6.2", "outlet-3.5m", "switch-3.9m", "machine-1.5m", "clutter", "blackboard")
SPEC = RecognizerSpec()


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("batch") / "run"
    root.mkdir()
    for i, name in enumerate(SCENES):
        cv2.imwrite(str(root / f"frame{i * 3}.png"), synth.render_lab(name, seed=i).image)
    return root


@pytest.fixture(scope="module")
def full_run(folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("full") / "full.jsonl"
    summary = run_batch(folder, SPEC, out, workers=2)
    return summary, out.read_text()


def without_elapsed(text):
    lines = [json.loads(line) for line in text.splitlines()]
    for obj in lines:
        obj.pop("elapsed_ms", None)
    return lines


def test_every_image_in_input_order_as_recognize_json(folder, full_run):
    summary, text = full_run
    names = list_images(folder)
    assert [n.rsplit("/", 1)[1] for n in names][:3] == ["frame0.png", "frame3.png", "frame6.png"]
    assert summary.images == summary.processed == len(SCENES) and summary.complete
    assert text.endswith("\n") and not summary.errors
    recognizer = SPEC.build()
    for name, line in zip(names, text.splitlines(), strict=True):
        obj = json.loads(line)
        assert tuple(obj) == RESULT_KEYS and obj["image"] == name
        result = recognizer.recognize(read_image(name))
        assert obj == result.to_json(name, obj["elapsed_ms"])
    counted = sum(len(obj["detections"]) for obj in without_elapsed(text))
    assert sum(summary.detections.values()) == counted > len(SCENES)


def test_in_process_run_equals_the_pool(folder, full_run, tmp_path):
    summary = run_batch(folder, SPEC.build(), tmp_path / "one.jsonl", workers=1)
    assert summary.processed == len(SCENES)
    assert without_elapsed((tmp_path / "one.jsonl").read_text()) == without_elapsed(full_run[1])


def test_unreadable_image_gives_an_error_line_and_the_batch_goes_on(folder, tmp_path):
    shutil.copytree(folder, tmp_path / "run")
    (tmp_path / "run" / "frame4.png").write_bytes(b"\x89PNG\r\n\x1a\n cut")
    out = tmp_path / "out.jsonl"
    summary = run_batch(tmp_path / "run", SPEC, out, workers=2)
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(lines) == len(SCENES) + 1 and summary.processed == len(SCENES) + 1
    bad = lines[2]
    assert set(bad) == {"image", "error"} and bad["image"].endswith("frame4.png")
    assert "a truncated PNG" in bad["error"]
    assert summary.errors == ((bad["image"], bad["error"]),)
    assert "error:" in summary.format()


def test_ctrl_c_inside_an_image_lets_its_line_be_written_and_stops(folder, full_run, tmp_path):
    import os
    import signal

    recognizer = SPEC.build()
    real = type(recognizer).recognize
    calls = []

    class Interrupted(type(recognizer)):
        def recognize(self, frame):
            calls.append(1)
            if len(calls) == 2:
                os.kill(os.getpid(), signal.SIGINT)  # as Ctrl-C inside a kernel: mid-image
            return real(self, frame)

    recognizer.__class__ = Interrupted
    out = tmp_path / "out.jsonl"
    summary = run_batch(folder, recognizer, out, workers=1)
    done = summary.processed
    assert summary.interrupted and 1 <= done < len(SCENES)
    assert f"interrupted with {len(SCENES) - done} images to go" in summary.format()
    assert without_elapsed(out.read_text()) == without_elapsed(full_run[1])[:done]


def test_interrupted_run_resumes_to_the_same_file(folder, full_run, tmp_path):
    out = tmp_path / "out.jsonl"

    def interrupt(done, total):
        if done == 3:
            raise KeyboardInterrupt

    first = run_batch(folder, SPEC, out, workers=2, progress=interrupt)
    assert first.interrupted and first.processed == 3 and not first.complete
    assert len(out.read_text().splitlines()) == 3 and out.read_text().endswith("\n")
    assert "run again to resume" in first.format()
    second = run_batch(folder, SPEC, out, workers=2)
    assert (second.skipped, second.processed) == (3, len(SCENES) - 3) and second.complete
    assert without_elapsed(out.read_text()) == without_elapsed(full_run[1])
    third = run_batch(folder, SPEC, out, workers=2)
    assert (third.skipped, third.processed) == (len(SCENES), 0)
    assert without_elapsed(out.read_text()) == without_elapsed(full_run[1])


def test_cut_short_last_line_is_repaired(folder, full_run, tmp_path):
    out = tmp_path / "out.jsonl"
    text = full_run[1]
    cut = len(text) - len(text.splitlines()[-1]) // 2 - 1
    out.write_text(text[:cut])
    images, repaired = scan_output(out)
    assert len(images) == len(SCENES) - 1 and repaired > 0
    assert out.read_text() == "".join(line + "\n" for line in text.splitlines()[:-1])
    out.write_text(text[:cut])
    summary = run_batch(folder, SPEC, out, workers=1)
    assert summary.repaired == repaired and summary.processed == 1
    assert without_elapsed(out.read_text()) == without_elapsed(text)


def test_foreign_output_is_refused_and_resume_false_starts_afresh(folder, tmp_path):
    out = tmp_path / "out.jsonl"
    out.write_text("hello\nworld\n")
    with pytest.raises(ValueError, match=r"out\.jsonl: line 1 is not a vislandmark batch line"):
        run_batch(folder, SPEC, out, workers=1)
    assert out.read_text() == "hello\nworld\n"
    summary = run_batch(folder, SPEC, out, workers=1, resume=False)
    assert summary.processed == len(SCENES) and "hello" not in out.read_text()


def test_bad_inputs_are_named_before_any_work(folder, tmp_path):
    out = tmp_path / "out.jsonl"
    with pytest.raises(ValueError, match=r"nothere\.yaml"):
        run_batch(folder, RecognizerSpec(targets=("nothere.yaml",)), out)
    with pytest.raises(SourceError, match="no such file"):
        run_batch(tmp_path / "missing", SPEC, out)
    with pytest.raises(ValueError, match="`workers` must be an integer >= 1"):
        run_batch(folder, SPEC, out, workers=0)
    assert not out.exists()


def test_records_and_single_files(folder):
    name = list_images(folder)[0]
    line, targets, error = recognize_file(name, SPEC.build())
    assert error is None and json.loads(line)["image"] == name and targets
    result = vl.Recognizer(vl.builtin_targets()).recognize(read_image(name))
    record = json.loads(line)
    assert record == result.to_json(name, record["elapsed_ms"])
    assert targets == [d["target"] for d in record["detections"]]
    spec = RecognizerSpec(targets=("outlet",), threshold=30)
    assert [t.name for t in spec.build().targets] == ["outlet"]


def test_dask_cluster_gives_the_same_lines(folder, full_run, tmp_path):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        summary = run_batch(folder, SPEC, tmp_path / "dask.jsonl", dask=client)
    assert summary.processed == len(SCENES) and not summary.errors
    assert without_elapsed((tmp_path / "dask.jsonl").read_text()) == without_elapsed(full_run[1])


# ------------------------------------------------------------------------------------------
# The batch command (runs once cli.py has _add_batch/_run_batch)


def test_batch_command(folder, full_run, tmp_path, capsys):
    out = tmp_path / "cli.jsonl"
    assert vl.cli.main(["batch", str(folder), "-o", str(out), "--workers", "1"]) == 0
    assert without_elapsed(out.read_text()) == without_elapsed(full_run[1])
    assert "7 images" in capsys.readouterr().out


def test_batch_command_errors_exit_2_with_one_line(folder, tmp_path, capsys):
    out = tmp_path / "cli.jsonl"
    assert vl.cli.main(["batch", str(tmp_path / "nowhere"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nowhere: no such file" in err
    shutil.copytree(folder, tmp_path / "run")
    (tmp_path / "run" / "frame0.png").write_bytes(b"")
    assert vl.cli.main(["batch", str(tmp_path / "run"), "-o", str(out), "--workers", "1"]) == 2
    assert "1 of 7 images could not be processed" in capsys.readouterr().err
