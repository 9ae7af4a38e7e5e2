// A plate with three through holes (genus 3): sharp edges, flat faces, cylindrical bores.
difference() {
    cube([30, 20, 8], center = true);
    for (x = [-9, 0, 9]) translate([x, 0, 0]) cylinder(h = 10, r = 3, center = true);
}
