// A USD scene for POV-Ray 3.7, for the mesh rows of benchmarks/bench_peer.py
// (scenes/mesh_teapot.usda: a triangle mesh on a floor, one point light, one
// diffuse + specular material). benchmarks/povray_export.py reads the stage
// with USD's API and writes its numbers to usd_scene_data.inc (give POV-Ray
// that file's folder with +L); this file, written by hand, says how POV-Ray's
// model expresses whitted's. The include file's points and directions are
// already left-handed (z negated), which keeps the image the same way round.
//
//   povray +Ibenchmarks/povray/usd_scene.pov +LFOLDER_OF_usd_scene_data.inc
//   +Oout.png +W640 +H480 -D -V Output_File_Type=N File_Gamma=sRGB

#version 3.7;

// One material of the include file's table, as a texture (and interior).
// ka scales Od times the ambient light (POV-Ray's ambient does the same), kd
// is diffuse, ks and the specular exponent are POV-Ray's phong and
// phong_size (a white highlight, (R.V)^n), kr is a constant reflection (no
// Fresnel). POV-Ray scales a transparent surface's own colour by
// (1 - transmit), so kd is divided by (1 - kt), and kt is transmit.
#macro Whitted_Texture(M)
    texture {
        pigment { rgbt <Material_Colour[M].x, Material_Colour[M].y, Material_Colour[M].z, Material_Kt[M]> }
        finish {
            ambient Material_Ka[M]
            diffuse Material_Kd[M] / (1 - Material_Kt[M])
            phong Material_Ks[M] phong_size Material_Exponent[M]
            specular 0
            reflection { Material_Kr[M] }
        }
    }
    interior { ior Material_Ior[M] }
#end

#include "usd_scene_data.inc"

global_settings {
    assumed_gamma 1.0              // compute in linear RGB, as whitted does
    ambient_light Ambient_Light    // whitted:ambientLight
    max_trace_level Max_Depth      // whitted:maxDepth: the primary ray and Max_Depth - 1 bounces
    adc_bailout 0                  // trace every ray to the depth limit, as whitted does
}

background { Background }          // whitted:backgroundColor

// USD's expandAperture (whitted's default): the window grows in width or
// height until it has the image's aspect ratio.
#declare Image_Aspect = image_width / image_height;
#if (Image_Aspect > Window_Width / Window_Height)
    #declare Film_Width = Window_Height * Image_Aspect;
    #declare Film_Height = Window_Height;
#else
    #declare Film_Width = Window_Width;
    #declare Film_Height = Window_Width / Image_Aspect;
#end

// A pinhole camera: the film of Film_Width x Film_Height at the end of
// Camera_Direction (the focal distance). The vectors are mirrored in z, so
// right stays right of the view in POV-Ray's left-handed frame.
camera {
    perspective
    location Camera_Location
    direction Camera_Direction
    right Camera_Right * Film_Width
    up Camera_Up * Film_Height
}

// SphereLights: point lights without distance falloff (POV-Ray's default: no fade).
Scene_Lights()
Scene_Objects()
