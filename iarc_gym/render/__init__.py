"""Drawing world states (never changing them)."""
