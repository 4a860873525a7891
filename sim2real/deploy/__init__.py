"""The deploy runtime: a fixed-rate, safe control loop from an ONNX policy to a ServoBus.

Imports numpy, onnxruntime and the hardware side only: never MuJoCo, never
``sim2real.sim``. A Raspberry Pi runs it.
"""
