"""One-off measurements quoted in the issues' closing notes; each prints its own table."""
