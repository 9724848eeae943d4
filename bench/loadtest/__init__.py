"""The parts of bench/load_api.py (the study server under HTTP load), one concern each."""
