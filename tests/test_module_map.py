"""docs/testing.md's module-to-tests table is the one tests/module_map.py makes from today's
tests, and every module of the master has a test file of its own or one that imports it."""
import module_map


def test_the_pages_module_map_is_todays():
    assert module_map.page_section() == module_map.markdown(), "python tests/module_map.py --write"


def test_every_module_of_the_master_has_tests_that_name_it():
    untested = [m for m, tests in module_map.module_map().items() if m.startswith("cosim.master.") and not tests]
    assert untested == []
