<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="2"/></sampler>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/><rfilter type="box"/></film>
    </sensor>
    <shape type="sphere"><point name="center" x="0" y="3" z="2"/><float name="radius" value="0.5"/>
        <emitter type="area"><rgb name="radiance" value="10"/></emitter></shape>
    <shape type="sphere"><bsdf type="dielectric"><float name="int_ior" value="0"/></bsdf></shape>
</scene>
