"""Learned peers, run in the simulator process as baseline planners (never in the service).

:mod:`.grconvnet`: GR-ConvNet's own Cornell model (onnxruntime); :mod:`.maps`: the
scikit-image post-processing it needs, in numpy and OpenCV.
"""
