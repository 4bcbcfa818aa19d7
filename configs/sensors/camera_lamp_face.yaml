# preset `lamp_face`: the realistic camera (camera.yaml) with signal lamps that emit from their face only, towards
# the traffic they face, as a lamp in its hooded housing does (RenderConfig.lamp_face_only; issue 13, session 23):
# with every face of a lamp box emitting, the focus view shows the cross street's lamps edge-on, in the opposite
# phase to the ego's. A rig with `camera: lamp_face` has its own sensor hash: its data must be collected anew.
render:
  lamp_face_only: true
