<scene version="3.0.0">
    <!-- A fractal terrain of 1 005 362 triangles (meshes/terrain.ply, written by
         `gen-scenes`: not committed, see README) lit by the hdri-studio sky: the stand-in for
         the CyclesPhi slides' 1.2 M-triangle Tatra T87 benchmark. Loads in ptlab and Mitsuba 3. -->
    <default name="spp" value="64"/>
    <default name="res" value="256"/>
    <default name="max_depth" value="8"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0, 4.5, 12" target="0, 0.4, -1" up="0, 1, 0"/>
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
        <string name="filename" value="../hdri-studio/textures/sky.exr"/>
    </emitter>

    <shape type="ply">
        <string name="filename" value="meshes/terrain.ply"/>
        <transform name="to_world">
            <scale value="6"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.45, 0.42, 0.38"/>
        </bsdf>
    </shape>
</scene>
