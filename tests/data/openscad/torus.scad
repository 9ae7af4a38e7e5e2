// A torus swept by rotate_extrude (genus 1).
rotate_extrude() translate([12, 0]) circle(r = 4);
