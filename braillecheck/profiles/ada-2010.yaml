name: ada-2010
title: ADA 2010 Standards 703.3 (US signage)
sources:
  - 2010 ADA Standards for Accessible Design, Table 703.3.1 Braille Dimensions
dot_pitch_mm:
  nominal: 2.413
  min: 2.286
  max: 2.54
  source: ADA 2010 Table 703.3.1 (0.090-0.100 in, exactly 2.286-2.540 mm; the table's bracketed 2.3-2.5 mm is rounded, and failed a sign at exactly 0.100 in)
cell_pitch_mm:
  nominal: 6.871
  min: 6.121
  max: 7.62
  source: ADA 2010 Table 703.3.1 (0.241-0.300 in, exactly 6.121-7.620 mm)
line_pitch_mm:
  nominal: 10.097
  min: 10.033
  max: 10.16
  source: ADA 2010 Table 703.3.1 (0.395-0.400 in, exactly 10.033-10.160 mm)
dot_diameter_mm:
  nominal: 1.549
  min: 1.499
  max: 1.6
  source: ADA 2010 Table 703.3.1 (0.059-0.063 in, exactly 1.499-1.600 mm)
position_deviation_mm:
  max: 0.2
  note: braillecheck's choice; the ADA table gives ranges of pitch only
dot_height_mm:
  nominal: 0.787
  min: 0.635
  max: 0.94
  source: ADA 2010 Table 703.3.1 (dot height 0.025-0.037 in, exactly 0.635-0.940 mm)
dot_shape: domed  # ADA 2010 703.3.1: braille dots shall be domed or rounded
