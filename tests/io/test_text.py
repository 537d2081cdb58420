"""The fast exact writers (orjson + the repr notation) against the plain ones they replace:
the same bytes, every float read back exactly."""

import hashlib
import json
import threading

import numpy as np
import pytest

from gltrack.io.atomic import write_durably
from gltrack.io.text import _csv_text_slow, csv_chunks, csv_text, fmt, json_float_list


def _awkward(rng, n):
    """Floats over the whole range, with the values whose notation differs between orjson and
    repr (magnitudes 1e-9 .. 1e-4), signed zeros, subnormals and integers."""
    x = rng.standard_normal(n) * 10.0 ** rng.integers(-30, 30, n)
    edge = [0.0, -0.0, 1e-9, 9.99e-10, 1e-5, 2e-5, -1e-5, 9.999e-5, 1e-4, -1e-4, 0.00012, 1e-7, -3e-8,
            10.00001, 1e15, 1e16, -1e17, 1e22, 2.0**53, 5e-324, 2.2250738585072014e-308,
            1.7976931348623157e308, 0.1, 1 / 3, 123456.0]
    x[:len(edge)] = edge
    x[len(edge):len(edge) + n // 10] *= 1e-5 / np.abs(x[len(edge):len(edge) + n // 10]).max()
    return x


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_csv_text_same_bytes_as_row_by_row(seed):
    rng = np.random.default_rng(seed)
    n = 5000
    cols = [np.arange(n)] + [_awkward(rng, n) for _ in range(4)]
    text = csv_text(["k", "a", "b", "c", "d"], cols)
    assert text == _csv_text_slow(["k", "a", "b", "c", "d"], cols, 1)
    # in pieces of any size (a long table is written piece by piece): the same bytes
    for rows in (1, 7, 4999, 5000, 5001):
        pieces = list(csv_chunks(["k", "a", "b", "c", "d"], cols, rows=rows))
        assert len(pieces) == -(-n // rows) and b"".join(pieces) == text.encode()
    assert b"".join(csv_chunks(list("abcd"), cols[1:], 0, rows=333)) == _csv_text_slow(list("abcd"), cols[1:], 0).encode()
    rows = [line.split(",") for line in text.splitlines()[1:]]
    for j in range(1, 5):  # exact round trip, -0.0 written as 0.0
        back = np.array([float(r[j]) for r in rows])
        assert np.array_equal(back, cols[j] + 0.0)
        assert not any(r[j] == "-0.0" for r in rows)
    assert [int(r[0]) for r in rows] == list(range(n))


def test_write_durably_reports_size_and_digest_of_what_it_wrote(tmp_path):
    pieces = [b"k,a\n", b"0,1.5\n" * 1000, b"", b"1,2.5\n"]
    size, sha = write_durably(tmp_path / "f.csv", iter(pieces))
    data = (tmp_path / "f.csv").read_bytes()
    assert data == b"".join(pieces) and size == len(data) and sha == hashlib.sha256(data).hexdigest()
    assert write_durably(tmp_path / "g", data) == (size, sha)


def test_write_durably_writes_behind_in_order_and_hands_errors_back(tmp_path):
    """Many pieces (written by the second thread while they are made): the same bytes in
    order; an error of the maker or of the writing reaches the caller, and no thread is left."""
    rng = np.random.default_rng(0)
    pieces = [rng.bytes(int(rng.integers(0, 5000))) for _ in range(200)]
    size, sha = write_durably(tmp_path / "many", iter(pieces))
    data = b"".join(pieces)
    assert (tmp_path / "many").read_bytes() == data
    assert (size, sha) == (len(data), hashlib.sha256(data).hexdigest())
    before = threading.active_count()

    def failing():
        yield from pieces[:50]
        raise ValueError("maker failed")

    with pytest.raises(ValueError, match="maker failed"):
        write_durably(tmp_path / "bad", failing())
    with pytest.raises(TypeError):  # the writing thread's error (str is not bytes)
        write_durably(tmp_path / "bad2", iter([b"a", "not bytes", *pieces]))
    assert threading.active_count() == before


def test_csv_text_edge_cases():
    assert csv_text(["k", "a"], [np.arange(0), np.zeros(0)]) == "k,a\n"
    one = [np.array([3]), np.array([1e-5])]
    assert csv_text(["k", "a"], one) == "k,a\n3,1e-05\n"
    floats_only = [np.array([2e-5, -0.0]), np.array([1.5, 1e-7])]
    assert csv_text(["a", "b"], floats_only, ints=0) == "a,b\n2e-05,1.5\n0.0,1e-07\n"
    # non-finite values take the row-by-row writer (nan, inf as repr writes them)
    bad = [np.arange(2), np.array([np.nan, np.inf])]
    assert csv_text(["k", "a"], bad) == "k,a\n0,nan\n1,inf\n"
    assert fmt(-0.0) == "0.0"


@pytest.mark.parametrize("seed", [0, 3])
def test_json_float_list_same_bytes_as_json(seed):
    x = _awkward(np.random.default_rng(seed), 5000)
    text = json_float_list(x)
    assert text == json.dumps(x.tolist())
    assert np.array_equal(np.array(json.loads(text)), x)
    assert json_float_list(np.array([-0.0])) == "[-0.0]"  # JSON keeps the sign, as json.dumps does
    assert json_float_list(np.zeros(0)) == "[]"
    with pytest.raises(ValueError):
        json_float_list(np.array([1.0, np.nan]))
