"""cosim/runtime/fmi_logging.py, which every FMU carries: a record goes to the queue of the
slave whose method runs innermost on the emitting thread, with the level as category and
fmi2OK/fmi2Warning as status; a record outside any slave's call goes to no queue.  Here on
pythonfmu's own Fmi2Slave, called directly (the FMUs run it through the slave library:
tests/test_build_fmu.py)."""
import logging
import threading

from pythonfmu import Fmi2Slave

from cosim.runtime import fmi_logging


class Helper:
    def __init__(self, logger):
        self.logger = logger

    def say(self, text):  # a method of an object that is no slave: the search goes on outwards
        self.logger.error(text)


class Model(Fmi2Slave):
    def __init__(self, logger, **kwargs):
        super().__init__(instance_name="m", **kwargs)
        self.logger, self.helper = logger, Helper(logger)

    def do_step(self, current_time, step_size):
        self.logger.debug("at %g", current_time)
        self.helper.say("from the helper")
        done = threading.Thread(target=self.logger.warning, args=("from a thread of the model's own",))
        done.start()
        done.join()
        return True


def test_records_go_to_the_queue_of_the_slave_whose_call_emits_them_and_nowhere_else(caplog):
    name = "cosim-test-fmi-logging"
    handler = fmi_logging.install(name)
    logger = logging.getLogger(name)
    try:
        first, second = Model(logger), Model(logger)
        logger.warning("outside any call")
        first.do_step(0.5, 0.1)
        said = [(m.status, m.category, m.msg) for m in first.log_queue]
        assert said == [(0, "DEBUG", "at 0.5"), (1, "ERROR", "from the helper")]
        assert second.log_queue == []
        assert logger.level == logging.DEBUG and logging.getLogger().level == logging.WARNING  # the process's own untouched
        assert "outside any call" in caplog.text and "from a thread of the model's own" in caplog.text  # the process's handlers
    finally:
        logger.removeHandler(handler)
        logger.setLevel(logging.NOTSET)


def test_every_level_has_a_category_named_after_it_and_a_status_below_error():
    assert list(fmi_logging.CATEGORIES) == [logging.getLevelName(level) for level in (10, 20, 30, 40, 50)]
    assert (fmi_logging.OK, fmi_logging.WARNING) == (0, 1)
