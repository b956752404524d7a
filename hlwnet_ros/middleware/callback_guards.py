"""Callback guards: a node's callbacks report their errors instead of ending the spin.

An extra of this project over rclpy, whose executors let a callback's exception end
``spin()`` (and with it the node process). Both backends wrap the callbacks a node gives
them in these guards:

* :class:`SubscriptionGuard` runs an optional ``validate(msg)`` hook first (a message it
  rejects is dropped with a warning), then the callback; an exception is logged with its
  traceback.
* :func:`guard_timer` logs a timer callback's exception.
* :func:`guard_service` logs a service callback's exception and returns :data:`NO_REPLY`,
  which the backends take as "send no reply" (the client times out, as with a server
  that died), instead of ROS's crash.

Reports are rate-limited per guard (:data:`REPORT_EVERY_S`), so a node can keep
receiving a flood of bad input without flooding its log. Logging goes through the
node's ``get_logger()`` (rclpy's own logger, so ``/rosout``, on the rclpy backend).

What stays on ``Node``: the ``validate=`` keyword of ``create_subscription`` (the nodes
pass their validators that way; it only hands them to :class:`SubscriptionGuard`), and
the guards are applied by ``create_subscription`` / ``create_timer`` / ``create_service``
themselves, because a callback rclpy's executor runs unguarded ends the process: every
callback must be guarded, not only those a node remembers to wrap.
"""

import time
import traceback

REPORT_EVERY_S = 1.0
"""Minimum seconds between two reports of one guard."""

NO_REPLY = object()
"""What a guarded service callback returns when it raised: the reply is not sent."""


class _Throttle:
    __slots__ = ('_last',)

    def __init__(self):
        self._last = float('-inf')

    def let_through(self) -> bool:
        now = time.monotonic()
        if now - self._last < REPORT_EVERY_S:
            return False
        self._last = now
        return True


def verdict_reason(validate, msg):
    """``None`` if ``validate(msg)`` accepts the message, else why it does not.

    ``validate`` returns ``None``/``True`` to accept and ``False`` or a reason string to
    reject; a validator that raises rejects (with the exception as the reason).
    """
    try:
        verdict = validate(msg)
    except Exception as exc:  # noqa: BLE001 - a broken validator must not kill the loop
        return f'validator raised {exc!r}'
    if verdict is None or verdict is True:
        return None
    return 'rejected by validate' if verdict is False else str(verdict)


class SubscriptionGuard:
    """``callback(msg)`` behind an optional ``validate`` hook and an exception guard.

    Args:
        callback: the node's ``callback(msg)``.
        logger: the node's logger (``warn`` for drops, ``error`` for exceptions).
        topic: topic name for the reports.
        validate: optional ``validate(msg)`` (see :func:`verdict_reason`).

    Attributes:
        dropped: messages not delivered (rejected, or reported undecodable by the backend
            through :meth:`drop`).
        errors: callbacks that raised.
    """

    __slots__ = ('callback', 'validate', 'topic', 'dropped', 'errors', '_logger', '_drops',
                 '_raises')

    def __init__(self, callback, logger, topic, validate=None):
        self.callback = callback
        self.validate = validate
        self.topic = topic
        self.dropped = 0
        self.errors = 0
        self._logger = logger
        self._drops = _Throttle()
        self._raises = _Throttle()

    def __call__(self, msg) -> None:
        """Validate and deliver one message."""
        if self.validate is not None:
            reason = verdict_reason(self.validate, msg)
            if reason is not None:
                self.drop(reason)
                return
        try:
            self.callback(msg)
        except Exception:  # noqa: BLE001 - report and keep spinning
            self.errors += 1
            if self._raises.let_through():
                self._logger.error(f'callback for {self.topic} raised:\n'
                                   f'{traceback.format_exc().rstrip()}')

    def drop(self, reason: str) -> None:
        """Count (and report, rate-limited) a message that is not delivered."""
        self.dropped += 1
        if self._drops.let_through():
            self._logger.warn(f'dropped a message on {self.topic}: {reason} '
                              f'({self.dropped} dropped so far)')


def guard_timer(callback, logger, what='timer callback'):
    """``callback()`` whose exception is logged (rate-limited) instead of raised."""
    throttle = _Throttle()

    def guarded():
        try:
            callback()
        except Exception:  # noqa: BLE001 - keep the executor alive
            if throttle.let_through():
                logger.error(f'{what} raised:\n{traceback.format_exc().rstrip()}')
    guarded.__wrapped__ = callback
    return guarded


def guard_service(callback, logger, service_name):
    """``callback(request, response)`` that returns :data:`NO_REPLY` if it raises.

    A callback returning something that is not a response (``None``: a forgotten
    ``return``) counts as raising.
    """
    throttle = _Throttle()
    response_type = None

    def guarded(request, response):
        nonlocal response_type
        response_type = response_type or type(response)
        try:
            result = callback(request, response)
            if not isinstance(result, response_type):
                raise TypeError(f'the callback returned {result!r}, not a '
                                f'{response_type.__name__}')
            return result
        except Exception:  # noqa: BLE001 - one bad request must not end the node
            if throttle.let_through():
                logger.error(f'service {service_name} callback raised (no reply sent):\n'
                             f'{traceback.format_exc().rstrip()}')
            return NO_REPLY
    guarded.__wrapped__ = callback
    return guarded
