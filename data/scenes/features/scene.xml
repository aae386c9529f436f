<scene version="3.0.0">
    <!-- ptlab's feature scene: a serialized mesh file (two meshes, written by `gen-scenes`),
         a shapegroup placed by three instances, a spot and a directional light (delta
         lights: reached by next-event estimation only), a dim constant environment, a
         gaussian reconstruction filter and a thin-lens camera focused on the torus.
         Loads in ptlab and Mitsuba 3. -->
    <default name="spp" value="64"/>
    <default name="res" value="128"/>
    <default name="max_depth" value="4"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="thinlens">
        <float name="fov" value="40"/>
        <float name="aperture_radius" value="0.25"/>
        <float name="focus_distance" value="4.6"/>
        <transform name="to_world">
            <lookat origin="0, 2.2, 4.2" target="0, 0.45, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>

    <bsdf type="diffuse" id="floor">
        <rgb name="reflectance" value="0.55, 0.55, 0.5"/>
    </bsdf>
    <bsdf type="diffuse" id="torus">
        <rgb name="reflectance" value="0.7, 0.25, 0.15"/>
    </bsdf>
    <bsdf type="diffuse" id="gem">
        <rgb name="reflectance" value="0.2, 0.45, 0.75"/>
    </bsdf>
    <bsdf type="roughconductor" id="metal">
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.25"/>
        <rgb name="eta" value="0.2, 0.9, 1.1"/>
        <rgb name="k" value="3.9, 2.4, 2.2"/>
    </bsdf>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="4"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <ref id="floor"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="4"/>
            <translate z="-2.5"/>
        </transform>
        <ref id="floor"/>
    </shape>

    <!-- Mesh 0 of the file: double precision with normals and uvs. -->
    <shape type="serialized">
        <string name="filename" value="meshes/shapes.serialized"/>
        <integer name="shape_index" value="0"/>
        <transform name="to_world">
            <rotate x="1" angle="20"/>
            <translate y="0.5"/>
        </transform>
        <ref id="torus"/>
    </shape>

    <!-- A pillar: a faceted gem (mesh 1 of the file) on a metal block. -->
    <shape type="shapegroup" id="pillar">
        <shape type="serialized">
            <string name="filename" value="meshes/shapes.serialized"/>
            <integer name="shape_index" value="1"/>
            <boolean name="face_normals" value="true"/>
            <transform name="to_world">
                <scale value="0.18"/>
                <translate y="0.55"/>
            </transform>
            <ref id="gem"/>
        </shape>
        <shape type="cube">
            <transform name="to_world">
                <scale x="0.14" y="0.15" z="0.14"/>
                <translate y="0.15"/>
            </transform>
            <ref id="metal"/>
        </shape>
    </shape>
    <shape type="instance">
        <ref id="pillar"/>
        <transform name="to_world">
            <translate x="-1.35" z="-0.3"/>
        </transform>
    </shape>
    <shape type="instance">
        <ref id="pillar"/>
        <transform name="to_world">
            <scale value="1.3"/>
            <rotate y="1" angle="30"/>
            <translate x="1.3" z="-0.5"/>
        </transform>
    </shape>
    <shape type="instance">
        <ref id="pillar"/>
        <transform name="to_world">
            <scale value="0.8"/>
            <rotate y="1" angle="-15"/>
            <translate x="0.2" z="1.0"/>
        </transform>
    </shape>

    <emitter type="spot">
        <rgb name="intensity" value="30, 27, 22"/>
        <float name="cutoff_angle" value="28"/>
        <float name="beam_width" value="18"/>
        <transform name="to_world">
            <lookat origin="0.6, 3.2, 1.2" target="0, 0.3, -0.2" up="0, 1, 0"/>
        </transform>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="0.7, -0.55, -0.45"/>
        <rgb name="irradiance" value="0.5, 0.6, 0.9"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.08"/>
    </emitter>
</scene>
