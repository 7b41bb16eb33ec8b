name: en-iso-17351
title: EN ISO 17351 (braille on packaging for medicinal products; Marburg Medium dimensions)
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
  nominal: 0.20
  min: 0.0
  source: EN ISO 17351:2013 (target dot height 0.20 mm)
  note: >-
    The standard sets no per-dot minimum: it limits shares of the readings (percentiles
    below). Every reading below 0.12 mm is still listed in summary.json (height.low_dots)
    and in the report.
  percentiles:
    - {percent: 5, min: 0.12}   # at most 5 % of the readings below 0.12 mm
    - {percent: 1, min: 0.10}   # at most 1 % of the readings below 0.10 mm
