"""The installed package is typed: it has the py.typed marker and the stubs of
its compiled module (run-tests.sh checks them with mypy and stubtest)."""

from importlib.resources import files


def test_the_installed_package_ships_py_typed_and_the_stubs():
    package = files("infimix")
    assert package.joinpath("py.typed").is_file()
    assert package.joinpath("_core.pyi").is_file()
