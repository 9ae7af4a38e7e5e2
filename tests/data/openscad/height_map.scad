// surface() of a height map (height_map.dat: 7 rows of 9 heights), centred and stretched.
scale([2, 2, 1.5]) surface(file = "height_map.dat", center = true);
