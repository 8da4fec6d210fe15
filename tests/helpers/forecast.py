"""The pass structure of the access-window forecast, by walking the steps: the oracle of
:func:`ssa_marl.sim.forecast.pass_tables` and of the pass observation features."""


def walk_pass(visible, k, horizon, dt):
    """The pass structure of one target at step ``k``, by walking the steps: the steps in
    view from ``k`` on, then the time from the end of that run to the next step in view
    (until the end of the episode if none; 0 if the run outlasts it)."""
    j = k
    while j <= horizon and visible[j]:
        j += 1
    if j > horizon:
        return j - k, 0.0
    later = [i for i in range(j, horizon + 1) if visible[i]]
    return j - k, (later[0] - j) * dt if later else (horizon - j + 1) * dt
