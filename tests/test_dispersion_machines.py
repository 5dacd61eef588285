"""A spec's run ids do not depend on the CPU. A drawn value's every bit is in its run id, and numpy
computes log and exp with AVX-512 code where the CPU has it, whose last bit differs from its other
code: scipy.stats.truncnorm's ppf gave other run ids on such a machine (the ids of the truncated
normal studies in tests/data moved with it). The same expansion with numpy's AVX-512 code switched
off (NPY_DISABLE_CPU_FEATURES) must give the same ids."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
IDS = ("import hashlib; from pipeline.spec.load import load_spec; from pipeline.expand.cases import run_ids; "
       "print(hashlib.sha256('\\n'.join(sorted(run_ids(load_spec('studies/mass_inertia_lhs.toml')))).encode())"
       ".hexdigest())")


def avx512_features() -> list[str]:
    """numpy's dispatched AVX-512 features that this CPU has (what NPY_DISABLE_CPU_FEATURES can turn off)."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:  # numpy < 2
        from numpy.core import _multiarray_umath as umath
    return [f for f in umath.__cpu_dispatch__ if ("AVX512" in f or f == "X86_V4") and umath.__cpu_features__.get(f)]


def ids_in_a_process(env: dict[str, str]) -> str:
    out = subprocess.run([sys.executable, "-c", IDS], cwd=REPO, env=env, capture_output=True, text=True,
                         check=True, timeout=120)
    return out.stdout.strip()


@pytest.mark.skipif(not avx512_features(), reason="this CPU has no AVX-512 code for numpy to switch off")
def test_a_truncated_normal_study_has_the_same_run_ids_with_numpys_avx512_code_off():
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    off = env | {"NPY_DISABLE_CPU_FEATURES": " ".join(avx512_features())}
    # the switch works: numpy's log of these numbers differs in some last bit with it off
    probe = "import numpy as np; x = np.random.default_rng(0).random(4096) + 0.5; print(np.log(x).tobytes().hex())"
    logs = [subprocess.run([sys.executable, "-c", probe], env=e, capture_output=True, text=True, check=True,
                           timeout=120).stdout
            for e in (env, off)]
    if logs[0] == logs[1]:
        pytest.skip("numpy's log is the same with its AVX-512 code off on this build")
    assert ids_in_a_process(env) == ids_in_a_process(off)
