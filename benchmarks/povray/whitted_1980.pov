// scenes/whitted_1980.usda translated by hand for POV-Ray 3.7, to time
// whitted's start-up against a mature ray tracer on the same scene
// (benchmarks/bench_startup.py). It matches the USD scene as closely as
// POV-Ray's model allows; what differs is listed in benchmarks/README.md.
//
// USD is right-handed and POV-Ray left-handed, both with +Y up: every
// z coordinate is negated, which keeps the image the same way round.
//
//   povray +Ibenchmarks/povray/whitted_1980.pov +O/tmp/w.png +W640 +H480 -D -V
//   Output_File_Type=N File_Gamma=sRGB

#version 3.7;

global_settings {
    assumed_gamma 1.0              // compute in linear RGB, as whitted does
    ambient_light rgb <1, 1, 1>    // whitted:ambientLight
    max_trace_level 5              // whitted:maxDepth 5: the primary ray and 4 bounces
    adc_bailout 0                  // trace every ray to the depth limit, as whitted does
}

background { rgb <0.25, 0.45, 0.85> }  // whitted:backgroundColor

// USD camera at (0, 2.8, 6.8), rotateX -15: it looks along (0, -sin 15, -cos 15).
// focalLength 35 over horizontalAperture 36: horizontal field of view 2 atan(18/35).
camera {
    perspective
    location <0, 2.8, -6.8>
    right x * image_width / image_height
    up y
    angle 54.43222311461495
    look_at <0, 2.8 - 0.25881904510252074, -6.8 + 0.9659258262890683>
}

// SphereLight intensity 0.75 and 0.4, white; whitted treats them as point
// lights without distance falloff (POV-Ray's default: no fade).
light_source { <4, 8, -6> color rgb 0.75 }
light_source { <-6, 6, -3> color rgb 0.4 }

// Materials: ka scales Od times the ambient light (POV-Ray's ambient does the
// same), kd is diffuse, ks and the specular exponent are POV-Ray's phong and
// phong_size (a white highlight, (R.V)^n), kr is a constant reflection (no
// Fresnel).
#declare Red = texture {
    pigment { rgb <0.85, 0.1, 0.06> }
    finish { ambient 0.15 diffuse 0.8 phong 0 specular 0 }
}
#declare Yellow = texture {
    pigment { rgb <0.95, 0.82, 0.1> }
    finish { ambient 0.15 diffuse 0.8 phong 0 specular 0 }
}

// Glass: kt 0.85 is transmit 0.85. POV-Ray scales a transparent surface's own
// colour by (1 - transmit), so kd 0.05 is written as 0.05 / 0.15.
sphere {
    <0.7, 1.1, -0.6>, 0.9
    texture {
        pigment { rgbt <1, 1, 1, 0.85> }
        finish { ambient 0 diffuse 0.05 / 0.15 phong 0.6 phong_size 120 specular 0 reflection { 0.1 } }
    }
    interior { ior 1.5 }
}

sphere {
    <-1.2, 1.3, 2.2>, 1.2
    texture {
        pigment { rgb <0.9, 0.9, 0.95> }
        finish { ambient 0.05 diffuse 0.15 phong 0.6 phong_size 60 specular 0 reflection { 0.8 } }
    }
}

// The floor: 8 x 8 unit tiles (USD bounded planes, zero thickness), centres
// x = -3.5 .. 3.5 and z = -5.5 .. 1.5 in USD; tile_i_j is red when i + j is even.
#declare I = 0;
#while (I < 8)
    #declare J = 0;
    #while (J < 8)
        #declare X = -3.5 + I;
        #declare Z = -(-5.5 + J);
        polygon {
            5, <X - 0.5, 0, Z - 0.5>, <X + 0.5, 0, Z - 0.5>, <X + 0.5, 0, Z + 0.5>, <X - 0.5, 0, Z + 0.5>, <X - 0.5, 0, Z - 0.5>
            texture { #if (mod(I + J, 2) = 0) Red #else Yellow #end }
        }
        #declare J = J + 1;
    #end
    #declare I = I + 1;
#end
