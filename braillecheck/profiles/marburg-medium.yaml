name: marburg-medium
title: Marburg Medium (EN ISO 17351 packaging, most of Europe)
sources:
  - DIN 32976:2007 Braille - Requirements and dimensions (Marburg Medium)
  - EN ISO 17351:2013 Packaging - Braille on packaging for medicinal products
dot_pitch_mm:
  nominal: 2.5
  min: 2.4
  max: 2.6
  source: DIN 32976 (nominal 2.5 mm)
  note: tolerance +-0.1 mm is braillecheck's choice (the issue's recommendation); the standard states the nominal
cell_pitch_mm:
  nominal: 6.0
  min: 5.8
  max: 6.2
  source: DIN 32976 (nominal 6.0 mm)
  note: tolerance +-0.2 mm is braillecheck's choice
line_pitch_mm:
  nominal: 10.0
  min: 9.8
  max: 10.2
  source: DIN 32976 (nominal 10.0 mm)
  note: tolerance +-0.2 mm is braillecheck's choice
dot_diameter_mm:
  nominal: 1.45
  min: 1.3
  max: 1.6
  source: DIN 32976 / EN ISO 17351 (base diameter 1.3-1.6 mm)
position_deviation_mm:
  max: 0.2
  note: >-
    braillecheck's choice: a dot may sit at most 0.2 mm from its ideal lattice position,
    the same as the cell and line pitch tolerance
dot_height_mm:
  nominal: 0.5
  min: 0.4
  max: 0.8
  source: DIN 32976 (paper braille; nominal dot height 0.5 mm as commonly cited)
  note: >-
    The text of DIN 32976 was not at hand when this was written: the nominal is the commonly
    cited value and min / max are braillecheck's choice. Braille on medicine packaging
    (EN ISO 17351) has its own, lower limits: use the en-iso-17351 profile there.
