name: california-sign
title: California Building Code 11B-703.3 (signs)
sources:
  - California Building Code, Chapter 11B, 11B-703.3 Braille
dot_pitch_mm:
  nominal: 2.5
  min: 2.4
  max: 2.6
  source: CBC 11B-703.3 (0.100 in)
  note: tolerance +-0.1 mm is braillecheck's choice
cell_pitch_mm:
  nominal: 7.6
  min: 7.4
  max: 7.8
  source: CBC 11B-703.3 (0.300 in)
  note: tolerance +-0.2 mm is braillecheck's choice
line_pitch_mm:
  nominal: 10.1
  min: 10.0
  max: 10.2
  source: CBC 11B-703.3 (0.395-0.400 in)
dot_diameter_mm:
  nominal: 1.55
  min: 1.5
  max: 1.6
  source: CBC 11B-703.3 (0.059-0.063 in)
position_deviation_mm:
  max: 0.2
  note: braillecheck's choice
dot_height_mm:
  nominal: 0.75
  min: 0.6
  max: 0.9
  source: CBC 11B-703.3.1 (dot height 0.025-0.037 in, as ADA 2010)
dot_shape: domed  # CBC 11B-703.3: domed or rounded dots
