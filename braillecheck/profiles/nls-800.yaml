name: nls-800
title: NLS Specification 800 (US books)
sources:
  - Library of Congress NLS Specification 800, Braille Books and Pamphlets, section 3.2
dot_pitch_mm:
  nominal: 2.34
  min: 2.24
  max: 2.44
  source: NLS 800 3.2 (0.092 in)
  note: tolerance +-0.1 mm is braillecheck's choice
cell_pitch_mm:
  nominal: 6.2
  min: 6.0
  max: 6.4
  source: NLS 800 3.2 (0.245 in)
  note: tolerance +-0.2 mm is braillecheck's choice
line_pitch_mm:
  nominal: 10.0
  min: 9.8
  max: 10.2
  source: NLS 800 3.2 (0.400 in)
  note: tolerance +-0.2 mm is braillecheck's choice
dot_diameter_mm:
  nominal: 1.44
  min: 1.34
  max: 1.54
  source: NLS 800 3.2 (0.057 in)
  note: tolerance +-0.1 mm is braillecheck's choice
position_deviation_mm:
  max: 0.2
  note: braillecheck's choice, as for the other profiles
dot_height_mm:
  nominal: 0.48
  min: 0.38
  max: 0.58
  source: NLS Specification 800, 3.2.1 (nominal 0.019 in, uniform within a transcription)
  note: tolerance +-0.1 mm is braillecheck's choice; the specification gives the nominal only
