// 200 primitives in a 10 x 20 grid, alternating spheres and cylinders, each touching its neighbours:
// the OpenSCAD benchmark model (scripts/bench_openscad.sh).
for (i = [0:9], j = [0:19])
  translate([3 * i, 3 * j, 0])
    if ((i + j) % 2 == 1) sphere(r = 1.2, $fn = 48);
    else cylinder(h = 3, r = 1, center = true, $fn = 48);
