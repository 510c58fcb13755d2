"""A status change is logged once when it changes, not on every step, and a status
that flaps is logged at most once per window with the count of changes left out."""
from ecolc_common.diagnostics import OK, REPEAT_WINDOW_S, WARN, DiagnosticsReporter, StatusLog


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
        return FakePublisher()


class FakePublisher:
    def publish(self, msg):
        pass


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_alternating_fallback_reasons_are_logged_once_each():
    node, clock = FakeNode(), FakeClock()
    diag = DiagnosticsReporter(node, clock=clock)
    diag.set_level(OK, "optimal control")                  # the start state's level: a new message
    for _ in range(20):                                      # 10 s of 0.5 s steps with the predictor down
        diag.set_level(WARN, "fallback: prediction stale or missing")
        diag.set_level(WARN, "fallback: no plan yet")
    assert node.logger.lines == [("info", "status: optimal control"),
                                 ("warn", "status: fallback: prediction stale or missing"),
                                 ("warn", "status: fallback: no plan yet")]
    assert (diag.level, diag.message) == (WARN, "fallback: no plan yet")   # published state still current
    clock.t += REPEAT_WINDOW_S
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


def test_a_flapping_status_is_logged_once_per_window_with_the_count_left_out():
    node, clock = FakeNode(), FakeClock()
    diag = DiagnosticsReporter(node, clock=clock)
    for _ in range(8):                                       # 2 s at 4 changes per second
        diag.set_level(WARN, "fallback: no plan yet")
        clock.t += 0.25
        diag.set_level(OK, "optimal control")
        clock.t += 0.25
    assert node.logger.lines == [("warn", "status: fallback: no plan yet"), ("info", "status: optimal control")]
    diag.publish()                                          # within the window: nothing more
    assert len(node.logger.lines) == 2
    clock.t += REPEAT_WINDOW_S
    diag.publish()                                          # the window passed: the status now, and the count
    assert node.logger.lines[-1] == ("info", "status: optimal control (14 status changes not logged since "
                                             "the last line)")
    assert diag.values["status_changes_suppressed"] == "14"
    diag.publish()
    assert len(node.logger.lines) == 3                      # nothing left to tell


def test_status_log_window():
    log = StatusLog(window_s=10.0)
    assert log.changed(WARN, "fallback", 0.0) and log.changed(OK, "ok", 1.0)   # "ok" was never logged
    assert not log.changed(WARN, "fallback", 2.0) and not log.changed(OK, "ok", 3.0)
    assert log.suppressed == 2 and not log.flush_due(5.0) and log.flush_due(11.0)
    assert log.take_suppressed() == 2 and log.suppressed == 0
    assert log.changed(WARN, "fallback", 12.0)             # a window after its last line: logged again
