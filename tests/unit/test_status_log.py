"""A status change is logged once when it changes, not on every step."""
from ecolc_common.diagnostics import OK, WARN, DiagnosticsReporter, StatusLog


class FakeLogger:
    def __init__(self):
        self.lines = []

    def info(self, m):
        self.lines.append(("info", m))

    def warning(self, m):
        self.lines.append(("warn", m))

    def error(self, m):
        self.lines.append(("error", m))


class FakeNode:
    def __init__(self):
        self.logger = FakeLogger()

    def get_logger(self):
        return self.logger

    def get_name(self):
        return "fake"

    def create_publisher(self, *args):
        return None


def test_alternating_fallback_reasons_are_logged_once_each():
    node = FakeNode()
    diag = DiagnosticsReporter(node)
    diag.set_level(OK, "optimal control")                  # the start state's level: a new message
    for _ in range(20):                                      # 10 s of 0.5 s steps with the predictor down
        diag.set_level(WARN, "fallback: prediction stale or missing")
        diag.set_level(WARN, "fallback: no plan yet")
    assert node.logger.lines == [("info", "status: optimal control"),
                                 ("warn", "status: fallback: prediction stale or missing"),
                                 ("warn", "status: fallback: no plan yet")]
    assert (diag.level, diag.message) == (WARN, "fallback: no plan yet")   # published state still current
    diag.set_level(OK, "optimal control")                   # recovery is a change
    diag.set_level(OK, "optimal control")
    diag.set_level(WARN, "fallback: no plan yet")           # the fault again: logged again
    assert len(node.logger.lines) == 5 and node.logger.lines[-1] == ("warn", "status: fallback: no plan yet")


def test_status_log_rules():
    log = StatusLog()
    assert not log.changed(OK, "ok")
    assert log.changed(OK, "running")          # new message, same level
    assert not log.changed(OK, "ok") and not log.changed(OK, "running")
    assert log.changed(WARN, "x") and not log.changed(WARN, "x")
    assert log.changed(OK, "ok")               # level change: logged, seen messages forgotten
    assert log.changed(WARN, "fallback: gap 3.1 m < 4.0 m")
    assert not log.changed(WARN, "fallback: gap 2.95 m < 4.0 m")   # same kind, other numbers
    assert log.changed(WARN, "fallback: solver failed")
