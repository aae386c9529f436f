<scene version="3.0.0">
    <!-- The Cornell Box, measured geometry (Cornell University Program of Computer
         Graphics, "Cornell Box Data"), diffuse walls and blocks, one area light.
         Meshes are written by `gen-scenes`. RGB reflectances and emission after
         Bitterli's "Rendering resources" (2016) cornell-box. Loads in ptlab and Mitsuba 3. The blocks shade flat
         (face_normals), as the measured box; the walls are planar quads, flat either way. -->
    <default name="spp" value="64"/>
    <default name="res" value="256"/>
    <default name="max_depth" value="8"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="39.3077"/>
        <string name="fov_axis" value="x"/>
        <float name="near_clip" value="10"/>
        <float name="far_clip" value="2800"/>
        <transform name="to_world">
            <lookat origin="278, 273, -800" target="278, 273, -799" up="0, 1, 0"/>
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

    <bsdf type="diffuse" id="white">
        <rgb name="reflectance" value="0.725, 0.71, 0.68"/>
    </bsdf>
    <bsdf type="diffuse" id="red">
        <rgb name="reflectance" value="0.63, 0.065, 0.05"/>
    </bsdf>
    <bsdf type="diffuse" id="green">
        <rgb name="reflectance" value="0.14, 0.45, 0.091"/>
    </bsdf>
    <bsdf type="diffuse" id="lamp">
        <rgb name="reflectance" value="0.78"/>
    </bsdf>

    <shape type="obj">
        <string name="filename" value="meshes/light.obj"/>
        <ref id="lamp"/>
        <emitter type="area">
            <rgb name="radiance" value="17, 12, 4"/>
        </emitter>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/floor.obj"/>
        <ref id="white"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/ceiling.obj"/>
        <ref id="white"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/back.obj"/>
        <ref id="white"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/red.obj"/>
        <ref id="red"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/green.obj"/>
        <ref id="green"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/shortblock.obj"/>
        <!-- The measured blocks are flat-faced boxes: an OBJ without normals
             would get Mitsuba's smooth vertex normals and look rounded. -->
        <boolean name="face_normals" value="true"/>
        <ref id="white"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/tallblock.obj"/>
        <!-- The measured blocks are flat-faced boxes: an OBJ without normals
             would get Mitsuba's smooth vertex normals and look rounded. -->
        <boolean name="face_normals" value="true"/>
        <ref id="white"/>
    </shape>
</scene>
