"""Custom loggers through simulate_fmu(logger=...), each in a subprocess."""

import json
import pathlib
import subprocess
import sys

from fmpy import extract

PROBE = pathlib.Path(__file__).with_name("logger_probe.py")


def probe(path, debug, start=None):
    args = [sys.executable, str(PROBE), str(path), "1" if debug else "0"]
    if start is not None:
        args.append(json.dumps(start))
    out = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_debug_logging_reaches_a_custom_logger(tentacle_fmu, tmp_path):
    # a folder with % and # in its name: the FMU escapes them (%% and ##),
    # fmpy's logger proxy formats the message (%% -> %)
    unzipdir = extract(str(tentacle_fmu), unzipdir=str(tmp_path / "50% #2 logs"))
    r = probe(unzipdir, True)
    assert r["error"] is None, r
    cats = {m["category"] for m in r["messages"]}
    assert {"logEvents", "logStep"} <= cats, cats
    inst = [m["message"] for m in r["messages"] if "instantiated" in m["message"]]
    assert inst and "50% ##2 logs" in inst[0], inst


def test_no_debug_messages_without_debug_logging(tentacle_fmu):
    r = probe(tentacle_fmu, False)
    assert r["error"] is None, r
    assert r["messages"] == [], r["messages"]


def test_errors_are_logged_with_the_reason(tentacle_fmu):
    r = probe(tentacle_fmu, False, {"h": -1.0})
    assert r["error"] is not None
    errors = [m for m in r["messages"] if m["status"] == 3]
    assert errors and errors[0]["category"] == "logStatusError", r
    assert "h = -1.0 is invalid" in errors[0]["message"], errors
