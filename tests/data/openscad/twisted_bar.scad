// A square bar extruded with a quarter turn of twist (genus 0).
linear_extrude(height = 30, center = true, twist = 90, slices = 60) square([12, 12], center = true);
