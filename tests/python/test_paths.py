"""A run from a folder whose path has spaces (and % and #): fmpy passes a
percent-encoded file:/// URI as fmuResourceLocation."""

import numpy as np
from fmpy import extract, simulate_fmu

from fmu_helpers import STEP, outputs, target_signals


def test_run_in_a_folder_with_spaces(tentacle_fmu, tmp_path):
    folder = tmp_path / "my models" / "100% #1 tentacle"
    folder.parent.mkdir(parents=True)
    unzipdir = extract(str(tentacle_fmu), unzipdir=str(folder))
    sig = target_signals(tentacle_fmu, "elongation")
    result = simulate_fmu(unzipdir, stop_time=0.2, step_size=STEP, output_interval=STEP,
                          input=sig[sig["time"] <= 0.2 + 1e-9], output=outputs(tentacle_fmu))
    assert len(result) == 21
    assert np.all(np.isfinite(result["tracking_error"]))
    assert result["marker[1].x"][-1] < result["marker[1].x"][0]
