"""Example sweep specs shipped with gaitjax (installed as ``gaitjax.examples``; ``gaitjax
examples`` lists them and copies them, and a command's SPEC may be one's name)."""
