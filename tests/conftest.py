import os

from hypothesis import HealthCheck, settings

# CI draws the same examples on every run (derandomize): a landing must not go red on a fresh random
# draw that no change caused (it happened: an agreement test's new draw hit a tolerance corner);
# the dev profile keeps drawing new examples (and hypothesis's database replays any failure)
settings.register_profile(
    "ci", max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", max_examples=25, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
