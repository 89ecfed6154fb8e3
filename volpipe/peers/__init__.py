"""Peer renderers of a volpipe scene for the speed/accuracy sweep: VTK (via
:mod:`volpipe.peers.vtkrender`) and yt (:mod:`volpipe.peers.ytrender`)."""
