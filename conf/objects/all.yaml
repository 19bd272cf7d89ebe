# Object set 'all' of bench.objects.OBJECT_SETS: all 20 DexYCB objects.
name: all
