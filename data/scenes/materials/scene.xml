<scene version="3.0.0">
    <!-- The material plugins beyond diffuse and explicit-IOR conductors (written by hand for
         ptlab): plastic, roughplastic (Mitsuba's defaults: Beckmann, alpha 0.1), named
         conductors (smooth "Au", rough "Cu"), mask with a 0/1 checkerboard opacity, and a
         greyscale JPEG bitmap (textures/tiles.jpg, by scripts/make-materials-jpeg.py, which
         says why greyscale). An area light and a dim constant environment. Loads in ptlab
         and Mitsuba 3. -->
    <default name="spp" value="64"/>
    <default name="res" value="128"/>
    <default name="max_depth" value="8"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="42"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0, 1.6, 5.2" target="0, 0.55, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <emitter type="constant">
        <rgb name="radiance" value="0.25, 0.3, 0.35"/>
    </emitter>

    <!-- Overhead area light facing down. -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.9" y="0.6"/>
            <rotate x="1" angle="90"/>
            <translate x="0.3" y="3.2" z="0.8"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="9, 8.5, 7.5"/>
        </emitter>
    </shape>

    <!-- Floor with the JPEG texture, repeated 4 times across. -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/tiles.jpg"/>
                <transform name="to_uv">
                    <scale value="4"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <!-- Back wall. -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="3" y="2"/>
            <translate y="2" z="-2"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.55, 0.55, 0.5"/>
        </bsdf>
    </shape>

    <!-- A screen with square holes (mask over a two-sided diffuse) between the spheres and
         the wall. -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="2.2" y="0.7"/>
            <translate y="1.25" z="-1.2"/>
        </transform>
        <bsdf type="mask">
            <texture type="checkerboard" name="opacity">
                <float name="color0" value="1"/>
                <float name="color1" value="0"/>
                <transform name="to_uv">
                    <scale x="6" y="2"/>
                </transform>
            </texture>
            <bsdf type="twosided">
                <bsdf type="diffuse">
                    <rgb name="reflectance" value="0.8, 0.75, 0.2"/>
                </bsdf>
            </bsdf>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-1.35" y="0.45" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.7, 0.12, 0.08"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.45" y="0.45" z="0.3"/>
        <float name="radius" value="0.45"/>
        <bsdf type="roughplastic">
            <rgb name="diffuse_reflectance" value="0.1, 0.25, 0.7"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.45" y="0.45" z="0.3"/>
        <float name="radius" value="0.45"/>
        <bsdf type="conductor">
            <string name="material" value="Au"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="1.35" y="0.45" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="roughconductor">
            <string name="material" value="Cu"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
    </shape>
</scene>
