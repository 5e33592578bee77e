"""Physical-mode plant: parameter records (params), named state (state), the plant written once (plant),
and what a run adds to its summary (summary)."""
