"""A minimal future for asynchronous service calls (the rclpy ``Future`` interface)."""


class Future:
    """Result of an asynchronous operation, completed by the spin loop."""

    def __init__(self):
        self._done = False
        self._cancelled = False
        self._result = None
        self._exception = None
        self._callbacks = []

    def done(self) -> bool:
        """Whether a result, an exception or a cancellation is set."""
        return self._done

    def cancelled(self) -> bool:
        """Whether :meth:`cancel` was called before completion."""
        return self._cancelled

    def cancel(self) -> None:
        """Give up on the result; done callbacks still run."""
        if not self._done:
            self._cancelled = True
            self._finish()

    def result(self):
        """Give the value of ``set_result`` (``None`` while pending), or raise the exception."""
        if self._exception is not None:
            raise self._exception
        return self._result

    def exception(self):
        """The stored exception, or ``None``."""
        return self._exception

    def set_result(self, result) -> None:
        """Complete with ``result`` and run the done callbacks."""
        self._result = result
        self._finish()

    def set_exception(self, exception) -> None:
        """Complete with ``exception`` and run the done callbacks."""
        self._exception = exception
        self._finish()

    def add_done_callback(self, callback) -> None:
        """Call ``callback(future)`` on completion (at once if already done)."""
        if self._done:
            callback(self)
        else:
            self._callbacks.append(callback)

    def _finish(self):
        self._done = True
        callbacks, self._callbacks = self._callbacks, []
        for callback in callbacks:
            callback(self)
