"""The run's records as the report reads them: run.json, environment.json, animation.json."""

from __future__ import annotations

import json

import pytest

from continuumlab.errors import ResultFileError
from continuumlab.pipeline.environment import write_environment
from continuumlab.report.run_files import RunEnvironment, RunRecord
from continuumlab.report.sections import provenance, run_record

RUN = {
    "mode": "measured",
    "data_source": "lab.csv",
    "config_sources": ["defaults", "run.toml"],
    "stages": [
        {
            "name": "data",
            "title": "Data",
            "status": "ran",
            "seconds": 1.25,
            "reason": "",
            "headline": {"data": "40 measured rows from lab.csv"},
        },
        {"name": "report", "title": "Report", "status": "pending"},
    ],
}


def test_the_runners_record_reads_back(tmp_path):
    (tmp_path / "run.json").write_text(json.dumps(RUN))  # as the runner writes it (no version)
    record = RunRecord.load(tmp_path)
    assert record.mode == "measured" and record.stages[0].seconds == 1.25
    assert record.stages[1].reason == "" and record.stages[1].seconds is None
    assert run_record(tmp_path)["stages"][0]["headline"] == RUN["stages"][0]["headline"]
    # and through save: the version is written, the content unchanged
    record.save(tmp_path / "again.json")
    assert json.loads((tmp_path / "again.json").read_text())["schema_version"] == 1
    assert RunRecord.load(tmp_path / "again.json") == record


def test_the_stages_as_a_frame(tmp_path):
    (tmp_path / "run.json").write_text(json.dumps(RUN))
    frame = RunRecord.load(tmp_path).to_frame()
    assert frame["status"].tolist() == ["ran", "pending"]
    assert frame.loc[0, "seconds"] == 1.25 and frame.loc[1, "reason"] == ""


def test_a_missing_run_record_is_a_plain_simulated_run(tmp_path):
    assert run_record(tmp_path) == {
        "mode": "simulated",
        "data_source": "simulator",
        "config_sources": [],
        "stages": [],
    }


def test_keys_a_newer_runner_adds_are_kept(tmp_path):
    doc = json.loads(json.dumps(RUN))
    doc["stages"][0]["estimate_s"] = 3.0
    doc["host"] = "lab-pc"
    (tmp_path / "run.json").write_text(json.dumps(doc))
    got = run_record(tmp_path)
    assert got["host"] == "lab-pc" and got["stages"][0]["estimate_s"] == 3.0


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda d: d.update(mode="dreamt"), "mode: Input should be 'simulated' or 'measured'"),
        (lambda d: d.update(stages={"data": 1}), "stages: Input should be a valid list"),
        (lambda d: d["stages"][0].pop("status"), "stages.0.status: missing key"),
        (lambda d: d["stages"][0].update(seconds="fast"), "stages.0.seconds: Input should be"),
        (lambda d: d.update(schema_version=2), "run record of schema version 2"),
    ],
)
def test_a_damaged_run_record_is_one_line(tmp_path, edit, needle):
    doc = json.loads(json.dumps(RUN))
    edit(doc)
    (tmp_path / "run.json").write_text(json.dumps(doc))
    with pytest.raises(ResultFileError) as err:
        run_record(tmp_path)
    assert str(err.value).startswith(str(tmp_path / "run.json")) and needle in str(err.value)


def test_the_environment_as_written_reads_back_and_is_shown(tmp_path):
    write_environment(tmp_path / "environment.json")
    env = RunEnvironment.load(tmp_path)
    assert env.python.count(".") == 2 and "numpy" in env.packages
    shown = provenance(tmp_path, {"stages": []}, [])["environment"]
    assert shown["continuumlab"] == env.continuumlab and shown["packages"] == env.packages
    doc = json.loads((tmp_path / "environment.json").read_text())
    doc["cores"] = "many"
    (tmp_path / "environment.json").write_text(json.dumps(doc))
    with pytest.raises(ResultFileError, match=r"environment\.json: cores: Input should be"):
        RunEnvironment.load(tmp_path)


# -- animation.json ---------------------------------------------------------------------


def test_the_animation_summary_round_trips_and_the_report_reads_it(tmp_path):
    from continuumlab.report.run_files import AnimationSummary
    from continuumlab.report.sections import closed_loop_section

    folder = tmp_path / "animation"
    written = AnimationSummary(
        best="poly2:GPR", rms_deviation_deg={"baseline": 4.25, "poly2:GPR": 1.5}
    ).save(folder)
    assert written == folder / "animation.json"
    raw = json.loads(written.read_text())
    assert raw == {
        "schema_version": 1,
        "best": "poly2:GPR",
        "rms_deviation_deg": {"baseline": 4.25, "poly2:GPR": 1.5},
    }
    files: list = []
    section = closed_loop_section(tmp_path, files)  # no closed loop: the sweep alone
    assert section["animation"]["best"] == "poly2:GPR"
    assert section["animation"]["rows"] == [["baseline", "4.250"], ["poly2:GPR", "1.500"]]
    assert (tmp_path / "tables" / "sweep_under_best.csv").is_file()


def test_an_animation_summary_written_before_versions_reads(tmp_path):
    from continuumlab.report.run_files import AnimationSummary

    (tmp_path / "animation.json").write_text('{"best": "GB", "rms_deviation_deg": '
                                             '{"baseline": 3.0, "GB": null}}')  # fmt: skip
    back = AnimationSummary.load(tmp_path)
    assert back.best == "GB" and back.rms_deviation_deg == {"baseline": 3.0, "GB": None}


@pytest.mark.parametrize(
    ("doc", "needle"),
    [
        ({"best": "GB", "rms_deviation_deg": {"baseline": 3.0}}, "has no 'GB'"),
        ({"best": "GB", "rms_deviation_deg": {"GB": 1.0}}, "has no 'baseline'"),
        ({"best": "GB", "rms_deviation_deg": {"baseline": "3", "GB": 1}}, "baseline"),
        ({"best": "GB", "rms_deviation_deg": {"baseline": -1.0, "GB": 1}}, "greater than"),
        ({"best": "GB", "rms_deviation_deg": {"baseline": 1, "GB": 1}, "x": 1}, "x: unknown"),
        ({"rms_deviation_deg": {"baseline": 1.0}}, "best: missing key"),
        ({"schema_version": 2, "best": "GB", "rms_deviation_deg": {}}, "schema version 2"),
    ],
)
def test_a_damaged_animation_summary_stops_the_report_with_one_line(tmp_path, doc, needle):
    from continuumlab.report.sections import closed_loop_section

    (tmp_path / "animation").mkdir()
    path = tmp_path / "animation" / "animation.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ResultFileError) as err:
        closed_loop_section(tmp_path, [])
    line = str(err.value)
    assert line.startswith(f"{path}: ") and needle in line and "\n" not in line
