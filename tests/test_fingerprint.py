"""The fingerprints of the bit-identity tests tell apart exactly what differs in its bits, and nothing else."""

import numpy as np
import pandas as pd

from fingerprint import differences, digest, frame_fingerprint


def test_a_digest_changes_with_the_last_bit_and_the_sign_of_zero_but_not_with_key_order():
    x = 0.1 + 0.2
    assert digest({"a": x, "b": 1}) == digest({"b": 1, "a": x})
    assert digest({"a": x}) != digest({"a": np.nextafter(x, 1.0)})
    assert digest([0.0]) != digest([-0.0])
    assert digest([float("nan")]) == digest([float("nan")])
    assert digest(np.arange(3.0)) != digest(np.arange(3.0).astype(np.float32))


def test_a_tables_fingerprint_leaves_the_wall_times_out_and_names_the_column_that_differs():
    a = pd.DataFrame({"x": [1.0, 2.0], "phase": ["open", "wrap"], "wall_time_s": [0.1, 0.2]})
    b = a.assign(wall_time_s=[0.3, 0.4])
    assert frame_fingerprint(a) == frame_fingerprint(b)
    c = a.assign(x=[1.0, np.nextafter(2.0, 3.0)])
    assert differences(frame_fingerprint(a), frame_fingerprint(c))[0].startswith("/values/x: ")
    assert differences(frame_fingerprint(a), frame_fingerprint(a[["phase", "x"]]))[0].startswith("/columns: ")
