"""Periodic timers on a node's clock (wall time, or sim time from ``/clock``).

As in rclpy, the first call comes one period after creation, calls missed while the loop
was busy are skipped (not bunched), and on a sim clock a timer only advances when
``/clock`` does; if sim time jumps backwards the timer restarts from the new time.
"""

import time
import traceback


class Timer:
    """Calls ``callback()`` every ``period_s`` seconds of ``clock`` time."""

    def __init__(self, ctx, logger, clock, period_s, callback):
        if not period_s > 0:
            raise ValueError(f'timer period must be > 0 s, got {period_s!r}')
        self.timer_period_ns = int(round(period_s * 1e9))
        self.callback = callback
        self.uses_sim_time = clock.uses_sim_time
        self._clock = clock
        self._logger = logger
        self._ctx = ctx
        self._canceled = False
        self._due = clock.now() + self.timer_period_ns
        self._last_error = 0.0
        ctx.timers.append(self)
        if self.uses_sim_time:
            ctx.clock_wakes_loop()  # a sim-time timer advances only when /clock arrives

    def time_until_next_call_ns(self) -> int:
        """Nanoseconds until the next call on this timer's clock."""
        return max(0, self._due - self._clock.now())

    def fire_if_due(self) -> bool:
        """Call the callback if its time has come (run by the spin loop)."""
        if self._canceled:
            return False
        now = self._clock.now()
        if now < self._due - self.timer_period_ns:  # sim time went backwards
            self._due = now + self.timer_period_ns
            return False
        if now < self._due:
            return False
        missed = (now - self._due) // self.timer_period_ns
        self._due += (missed + 1) * self.timer_period_ns
        try:
            self.callback()
        except Exception:  # noqa: BLE001 - report and keep spinning
            if time.monotonic() - self._last_error >= 1.0:
                self._last_error = time.monotonic()
                self._logger.error(f'timer callback raised:\n{traceback.format_exc().rstrip()}')
        return True

    def cancel(self) -> None:
        """Stop calling back."""
        self._canceled = True

    def is_canceled(self) -> bool:
        """Whether :meth:`cancel` was called."""
        return self._canceled

    def reset(self) -> None:
        """Restart: next call one period from now."""
        self._canceled = False
        self._due = self._clock.now() + self.timer_period_ns

    def destroy(self) -> None:
        """Cancel and forget the timer."""
        self._canceled = True
        if self in self._ctx.timers:
            self._ctx.timers.remove(self)
