// The sphere-count series of benchmarks/bench_peer.py, for POV-Ray 3.7: the
// scene benchmarks/sphere_scenes.py writes as USD for whitted, translated by
// hand. The numbers (camera, light, colours, the spheres) come from the
// include file that module writes beside the USD file, so both programs read
// the same values; this file only says how POV-Ray's model expresses them.
//
// USD is right-handed and POV-Ray left-handed, both with +Y up: every
// z coordinate is negated, which keeps the image the same way round.
//
//   povray +Ibenchmarks/povray/spheres.pov +LFOLDER_OF_spheres_data.inc +Oout.png
//   +W320 +H240 -D -V Output_File_Type=N File_Gamma=sRGB

#version 3.7;

#include "spheres_data.inc"

#declare Flip = <1, 1, -1>;  // USD (right-handed) to POV-Ray (left-handed)

global_settings {
    assumed_gamma 1.0              // compute in linear RGB, as whitted does
    ambient_light Ambient_Light    // whitted:ambientLight
    max_trace_level Max_Depth      // whitted:maxDepth: 1 is primary rays with shadows, no bounces
    adc_bailout 0                  // trace every ray to the depth limit, as whitted does
}

background { Background }          // whitted:backgroundColor

// The USD camera sits at Eye and looks down -Z (no rotation). Its horizontal
// field of view is 2 atan(aperture / 2 / focal length); the vertical one
// follows from the image's aspect ratio, as whitted conforms the aperture.
camera {
    perspective
    location Eye * Flip
    right x * image_width / image_height
    up y
    angle degrees(2 * atan2(Horizontal_Aperture / 2, Focal_Length))
    look_at (Eye - z) * Flip
}

// A SphereLight of radius 0: a point light without distance falloff
// (POV-Ray's default: no fade), white, of intensity Light_Intensity.
light_source { Light_Position * Flip color rgb Light_Intensity }

// The materials: ka scales the colour times the ambient light (POV-Ray's
// ambient does the same), kd is diffuse; no highlight (phong and POV-Ray's
// default specular off), no reflection.
#declare Textures = array[Palette_Size];
#for (K, 0, Palette_Size - 1)
    #declare Textures[K] = texture {
        pigment { rgb Palette[K] }
        finish { ambient Ka diffuse Kd phong 0 specular 0 }
    }
#end

#for (I, 0, Sphere_Count - 1)
    sphere { Centres[I] * Flip, Radii[I] texture { Textures[Looks[I]] } }
#end
