"""Run in a subprocess by test_logger.py (fmpy keeps a dangling logger
pointer after simulate_fmu(logger=...), which crashes later FMUs in the same
process). Prints the captured log messages as JSON.

usage: logger_probe.py FMU_OR_FOLDER DEBUG_LOGGING(0|1) [START_VALUES_JSON]
"""

import json
import os
import sys
import tempfile

from fmpy import extract, simulate_fmu

messages = []


def logger(component_environment, instance_name, status, category, message):
    messages.append({"status": int(status), "category": category.decode(), "message": message.decode()})


def main():
    path, debug = sys.argv[1], sys.argv[2] == "1"
    start = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
    error = None
    # an .fmu is extracted here, not by simulate_fmu, which leaves its
    # folder behind when the simulation raises
    with tempfile.TemporaryDirectory() as tmp:
        if os.path.isfile(path):
            path = extract(path, unzipdir=tmp)
        try:
            simulate_fmu(path, stop_time=0.03, step_size=0.01, output_interval=0.01, debug_logging=debug,
                         logger=logger, start_values=start)
        except Exception as e:  # the error is part of what the test checks
            error = str(e)
    print(json.dumps({"messages": messages, "error": error}))


if __name__ == "__main__":
    main()
