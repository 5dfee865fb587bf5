"""Training entry points: SB3 adapters and CleanRL-like examples (imports ost_env, never back)."""
