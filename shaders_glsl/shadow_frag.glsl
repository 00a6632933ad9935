/* Depth only: the rasteriser writes the depth. */
void main()
{
}
