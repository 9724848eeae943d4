"""Running a study on Prolific through its API: publish, submission sync, approval, bonuses.

Optional: on when NATPROG_PROLIFIC_TOKEN is set. `client` speaks Prolific's documented API;
the other modules apply what it says to the study's database.
"""
