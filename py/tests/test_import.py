import tpkit


def test_version():
    assert tpkit.__version__ == "0.1.0"
