// A rounded box as the hull of eight corner spheres (genus 0).
hull() {
    for (x = [-10, 10], y = [-6, 6], z = [-4, 4]) translate([x, y, z]) sphere(r = 3);
}
