<scene version="3.0.0">
    <!-- A glossy and a diffuse object on a diffuse floor under a procedural sky with a
         sun disc (textures/sky.exr, written by `gen-scenes`). Loads in ptlab and Mitsuba 3. -->
    <default name="spp" value="64"/>
    <default name="res" value="256"/>
    <default name="max_depth" value="8"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="35"/>
        <string name="fov_axis" value="smaller"/>
        <transform name="to_world">
            <lookat origin="0, 2.2, 6.5" target="0, 0.7, 0" up="0, 1, 0"/>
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

    <emitter type="envmap">
        <string name="filename" value="textures/sky.exr"/>
        <float name="scale" value="1"/>
    </emitter>

    <!-- Glossy: a rough gold sphere (GGX, Mitsuba's Au RGB constants). -->
    <shape type="sphere">
        <point name="center" x="-0.9" y="0.8" z="0"/>
        <float name="radius" value="0.8"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.12"/>
            <rgb name="eta" value="0.143119, 0.374957, 1.442479"/>
            <rgb name="k" value="3.983160, 2.385721, 1.603215"/>
        </bsdf>
    </shape>

    <!-- Diffuse: a rotated cube. -->
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.55"/>
            <rotate y="1" angle="30"/>
            <translate x="1.0" y="0.55" z="0.3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.75, 0.25, 0.2"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="6"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5"/>
        </bsdf>
    </shape>
</scene>
