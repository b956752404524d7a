"""Periodic timers on a node's clock (wall time, or sim time from ``/clock``).

As in rclpy, the first call comes one period after creation, calls missed while the loop
was busy are skipped (not bunched), and on a sim clock a timer only advances when
``/clock`` does; if sim time jumps backwards the timer restarts from the new time.
"""


class Timer:
    """Calls ``callback()`` every ``period_s`` seconds of ``clock`` time.

    The node hands it a guarded callback (:func:`..callback_guards.guard_timer`).
    """

    def __init__(self, ctx, clock, period_s, callback):
        if not period_s > 0:
            raise ValueError(f'timer period must be > 0 s, got {period_s!r}')
        self.timer_period_ns = int(round(period_s * 1e9))
        self.callback = callback
        self.uses_sim_time = clock.ros_time_is_active
        self._clock = clock
        self._ctx = ctx
        self._canceled = False
        self._due = clock.now_ns() + self.timer_period_ns
        ctx.timers.append(self)
        if self.uses_sim_time:
            ctx.clock_wakes_loop()  # a sim-time timer advances only when /clock arrives

    def time_until_next_call_ns(self) -> int:
        """Nanoseconds until the next call on this timer's clock."""
        return max(0, self._due - self._clock.now_ns())

    def fire_if_due(self) -> bool:
        """Call the callback if its time has come (run by the spin loop)."""
        if self._canceled:
            return False
        now = self._clock.now_ns()
        if now < self._due - self.timer_period_ns:  # sim time went backwards
            self._due = now + self.timer_period_ns
            return False
        if now < self._due:
            return False
        missed = (now - self._due) // self.timer_period_ns
        self._due += (missed + 1) * self.timer_period_ns
        self.callback()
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
        self._due = self._clock.now_ns() + self.timer_period_ns

    def destroy(self) -> None:
        """Cancel and forget the timer."""
        self._canceled = True
        if self in self._ctx.timers:
            self._ctx.timers.remove(self)
