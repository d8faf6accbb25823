# The scenes, views and sizes of the image-accuracy study, sourced by
# make-references.sh and image-curves.sh ($scenes: the shared scenes).
cbox_scene="$here/examples/scenes/cbox.mgf"
cbox_view="-vp 0.278 0.273 -0.8 -vd 0 0 1 -vu 0 1 0 -vh 39.3"
cbox_size=256
office_scene="$scenes/renderpark/office3/office.mgf"
office_view="-vp -1.829 2.534 0 -vd 1 0 0 -vu 0 1 0 -vh 70"
office_size=128
cube_scene="$scenes/renderpark/cube.mgf"
cube_view="-vp 1.186 3.779 5.381 -vd 1 0.3 -0.1 -vu 0 0 1 -vh 80"
cube_size=128
# the RenderPark soda shop (mirrors and glass), the view qmcgi-render
# chooses for it
soda_scene="$scenes/renderpark/soda.mgf"
soda_view="-vp 0.508 1.215 -2.794 -vd 0 0 1 -vu 0 1 0 -vh 60"
soda_size=128
# the diagonals of the scenes' bounding boxes, metres
cbox_diag=0.961
office_diag=7.009
cube_diag=17.206
soda_diag=11.620
