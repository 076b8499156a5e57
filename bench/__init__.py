"""The harness: problem files, the independent verifier, trajectory export, the CLI."""
