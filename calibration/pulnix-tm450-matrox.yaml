# Conversion table of the thesis's camera and grabber (Pulnix TM-450, Matrox board):
# frame-grabber reading -> logarithmic gray level (thesis Appendix C, section 4.1).
# Index i of `convert` is the reading i (0..255). Levels 10..255 follow eq. 4-3,
# C = 148 log10(O) - 101.4; readings under 10 are left unchanged.
# The transcription lost the rows for readings 24, 51, 78, 105, 132, 159, 186 and 213;
# each of them is filled here by linear interpolation of its two neighbours, rounded half up.
name: pulnix-tm450-matrox
description: Pulnix TM-450 camera with Matrox grabber, 16 mm lens (thesis Appendix C)
bits: 8
floor: 10
interpolated: [24, 51, 78, 105, 132, 159, 186, 213]
convert:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 13, 17, 20, 23, 26]  # readings 0..15
  - [29, 32, 34, 37, 39, 41, 43, 45, 47, 49, 51, 52, 54, 55, 57, 58]  # readings 16..31
  - [59, 61, 62, 63, 64, 65, 66, 67, 68, 69, 71, 72, 73, 74, 75, 76]  # readings 32..47
  - [76, 78, 79, 80, 81, 82, 83, 84, 85, 86, 87, 88, 89, 89, 90, 91]  # readings 48..63
  - [92, 93, 94, 95, 96, 96, 97, 98, 99, 100, 101, 102, 103, 103, 104, 105]  # readings 64..79
  - [106, 107, 108, 109, 110, 110, 111, 112, 113, 114, 114, 115, 116, 117, 117, 118]  # readings 80..95
  - [119, 120, 120, 121, 122, 123, 124, 125, 127, 128, 129, 130, 131, 132, 133, 134]  # readings 96..111
  - [135, 135, 136, 137, 138, 139, 140, 141, 142, 142, 143, 144, 145, 146, 147, 148]  # readings 112..127
  - [149, 150, 151, 152, 153, 154, 155, 156, 157, 158, 158, 159, 160, 161, 162, 162]  # readings 128..143
  - [163, 164, 165, 166, 167, 168, 168, 169, 170, 171, 172, 173, 174, 175, 176, 177]  # readings 144..159
  - [177, 178, 179, 180, 180, 181, 182, 183, 184, 184, 185, 186, 186, 187, 188, 189]  # readings 160..175
  - [189, 190, 191, 192, 193, 193, 194, 195, 195, 196, 197, 198, 198, 199, 200, 200]  # readings 176..191
  - [201, 202, 202, 203, 204, 204, 205, 205, 206, 207, 207, 208, 208, 209, 210, 210]  # readings 192..207
  - [211, 212, 212, 213, 214, 215, 216, 216, 217, 218, 218, 219, 220, 221, 221, 222]  # readings 208..223
  - [223, 223, 224, 225, 225, 226, 226, 227, 228, 228, 229, 229, 230, 231, 231, 232]  # readings 224..239
  - [232, 234, 236, 238, 239, 241, 242, 244, 245, 247, 248, 249, 251, 252, 253, 255]  # readings 240..255
