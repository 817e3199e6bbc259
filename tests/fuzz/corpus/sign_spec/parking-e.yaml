# The "Parking allowed" (R-6b style) sign of ../shared/spec/sign.md: a white disc with a red ring
# and a black letter E. Every signloc tool reads this file (renderer, detector template, P3P).
# Units: metres. Colours: sRGB 8-bit [r, g, b].
# Sign frame {E}: origin at the centre of the E's bounding box (= disc centre), x right as seen by
# a viewer facing the sign, y up, z out of the face. Corners p0 (-w/2, +h/2) top-left,
# p1 (+w/2, +h/2) top-right, p2 (-w/2, -h/2) bottom-left, p3 (+w/2, -h/2) bottom-right.
format: signloc-sign-spec
version: 1
name: parking-e
disc:
  radius_m: 0.25
  white_radius_m: 0.20
  ring_rgb: [200, 30, 40]
  white_rgb: [240, 240, 240]
letter_e:
  width_m: 0.16
  height_m: 0.24
  stroke_m: 0.045
  middle_arm_length_m: 0.13
  rgb: [20, 20, 20]
