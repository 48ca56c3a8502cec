"""Stop signals during a run: SIGTERM and SIGHUP end it the way Ctrl-C does."""

import signal
import threading


class Interrupted(BaseException):
    """A stop signal (SIGTERM, SIGHUP) that ends the run the way Ctrl-C does."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class StopSignals:
    """While a run is on (main thread only): SIGTERM and SIGHUP raise Interrupted once; later ones
    are ignored, so that closing the transport (telling the agents to stop) is not cut short."""

    SIGNALS = (signal.SIGTERM, signal.SIGHUP)

    def __enter__(self):
        self.previous = {}
        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, self._raise) for s in self.SIGNALS}
        return self

    def _raise(self, signum, _frame):
        for s in self.SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        raise Interrupted(signum)

    def __exit__(self, *exc):
        for s, handler in self.previous.items():
            signal.signal(s, handler)
