// text(): raised letters on a plate (OpenSCAD's default font, Liberation Sans).
union() {
    cube([44, 14, 2]);
    translate([22, 7, 1]) linear_extrude(height = 2) text("RQ8", size = 8, halign = "center", valign = "center");
}
