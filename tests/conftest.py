import warnings

import pytest

import brake_env  # noqa: F401  (registers the env)


@pytest.fixture
def no_warnings():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield caught
    msgs = [str(w.message) for w in caught if "nopython" not in str(w.message)]
    assert msgs == [], msgs
