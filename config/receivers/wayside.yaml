# Wayside microphone of the pass-by test: 7.5 m from the track centre line,
# 1.2 m above the rail head (ISO 3095:2013 measurement position).
# distance_m is used as the source-receiver distance; the near-side wheel is
# in fact about 0.75 m nearer than the track centre line (+0.9 dB at 6.75 m).
# The prediction treats the wheel as an incoherent point source over
# reflecting ground: L_p = L_W - 10 lg(2 pi r^2) (doc/model.md, "Radiation").
name: wayside
distance_m: 7.5
height_m: 1.2
ground: reflecting
source: ISO 3095 pass-by position
