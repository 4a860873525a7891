"""Policy files: the JSON a run writes (and, later, the ONNX it exports)."""
