"""Peer renderers of a volpipe scene for the speed/accuracy sweep: VTK (via
:mod:`volpipe.reference`) and yt (:mod:`volpipe.peers.ytrender`)."""
