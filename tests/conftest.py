import sys
from pathlib import Path

# Shared test helpers (independent references, model builders) live next to this file.
sys.path.insert(0, str(Path(__file__).parent))
