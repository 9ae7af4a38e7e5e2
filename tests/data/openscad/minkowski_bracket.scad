// An L-shaped bracket rounded by minkowski with a sphere, then drilled (genus 1). The rounding comes before
// the difference, as rangequad requires (the offset of a difference is refused).
difference() {
    minkowski() {
        union() {
            cube([24, 16, 4]);
            cube([4, 16, 18]);
        }
        sphere(r = 1.5);
    }
    translate([14, 8, -5]) cylinder(h = 14, r = 3);
}
