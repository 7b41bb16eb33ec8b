name: ada-2010
title: ADA 2010 Standards 703.3 (US signage)
sources:
  - 2010 ADA Standards for Accessible Design, Table 703.3.1 Braille Dimensions
dot_pitch_mm:
  nominal: 2.4
  min: 2.3
  max: 2.5
  source: ADA 2010 Table 703.3.1 (0.090-0.100 in, about 2.3-2.5 mm)
cell_pitch_mm:
  nominal: 6.85
  min: 6.1
  max: 7.6
  source: ADA 2010 Table 703.3.1 (0.241-0.300 in, about 6.1-7.6 mm)
line_pitch_mm:
  nominal: 10.1
  min: 10.0
  max: 10.2
  source: ADA 2010 Table 703.3.1 (0.395-0.400 in, about 10.0-10.2 mm)
dot_diameter_mm:
  nominal: 1.55
  min: 1.5
  max: 1.6
  source: ADA 2010 Table 703.3.1 (0.059-0.063 in, about 1.5-1.6 mm)
position_deviation_mm:
  max: 0.2
  note: braillecheck's choice; the ADA table gives ranges of pitch only
dot_height_mm:
  nominal: 0.75
  min: 0.6
  max: 0.9
  source: ADA 2010 Table 703.3.1 (dot height 0.025-0.037 in, about 0.6-0.9 mm)
dot_shape: domed  # ADA 2010 703.3.1: braille dots shall be domed or rounded
