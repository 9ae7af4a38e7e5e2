// import() of a mesh made elsewhere (house.stl: a 20 x 12 x 10 block under a steep gable roof, ridge at 22),
// drilled through from gable to gable.
difference() {
    import("house.stl");
    translate([-1, 6, 5]) rotate([0, 90, 0]) cylinder(r = 3, h = 22);
}
